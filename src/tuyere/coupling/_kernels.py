"""Compiled kernels of the particle-to-grid mapping (private; see void_fraction.py, exchange.py)."""

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _wrap(i, n, periodic):
    """An index along one axis wrapped (periodic) or clamped into [0, n)."""
    if periodic:
        return i % n
    return min(max(i, 0), n - 1)


@njit(cache=True, parallel=True)
def subpoint_index(position, radius, unit_points, origin, spacing, shape, shift, periodic):
    """Flat index of every sub-point of every particle on each of G grids, (G, N, M).

    Sub-point k of particle i sits at ``position[i] + radius[i] * unit_points[k]``.
    On grid g, along axis a, the index is floor((x - origin) / spacing + shift[g, a]):
    shift 0 gives the cell holding the point, 0.5 the nearest face; grid g has the
    shape ``shape[g]`` and its axes clamp or, where ``periodic[g, a]``, wrap. The G
    grids share origin and spacing (the cells and the three face grids of one gas
    grid), so each sub-point's (x - origin) / spacing is computed once for all of them.
    """
    n, m, ng = position.shape[0], unit_points.shape[0], shape.shape[0]
    out = np.empty((ng, n, m), dtype=np.int64)
    for i in prange(n):  # a particle writes only its own rows
        for k in range(m):
            q0 = (position[i, 0] + radius[i] * unit_points[k, 0] - origin[0]) / spacing[0]
            q1 = (position[i, 1] + radius[i] * unit_points[k, 1] - origin[1]) / spacing[1]
            q2 = (position[i, 2] + radius[i] * unit_points[k, 2] - origin[2]) / spacing[2]
            for g in range(ng):
                s0, s1, s2 = shape[g, 0], shape[g, 1], shape[g, 2]
                i0 = _wrap(int(np.floor(q0 + shift[g, 0])), s0, periodic[g, 0])
                i1 = _wrap(int(np.floor(q1 + shift[g, 1])), s1, periodic[g, 1])
                i2 = _wrap(int(np.floor(q2 + shift[g, 2])), s2, periodic[g, 2])
                out[g, i, k] = (i0 * s1 + i1) * s2 + i2
    return out


@njit(cache=True, parallel=True)
def face_weights(index, solved):
    """Weights of the sub-points on the faces the gas solves, (G, N, M) of the indices ``index``
    (G, N, M) and the flags ``solved`` (G, F): on grid g, 1/count of a sphere's solved
    sub-points on each, 0 on the others (all 0 when none is solved).

    Its own kernel: in `subpoint_index`'s body (or in a second loop beside it, which numba
    fuses with the first) it made that loop three times slower.
    """
    ng, n, m = index.shape
    weight = np.empty((ng, n, m))
    for i in prange(n):  # a particle writes only its own rows
        for a in range(ng):
            count = 0
            for k in range(m):
                if solved[a, index[a, i, k]]:
                    count += 1
            w = 1.0 / count if count > 0 else 0.0
            for k in range(m):
                weight[a, i, k] = w if solved[a, index[a, i, k]] else 0.0
    return weight


@njit(cache=True, parallel=True)
def deposit(index, weight, values, n_nodes, ranges):
    """out[index[i, k]] += weight[i, k] * values[i]; values (N, C), out (n_nodes, C).

    Parallel over ``ranges`` node ranges (the caller's thread count): range r owns the nodes
    [edge[r], edge[r + 1]) and adds the contributions that land there in the order of the
    particles and their sub-points. Each node is summed by one thread, from 0 and in the order
    of the serial loop, so the result is the serial loop's to the bit at any number of ranges
    or threads. Range r's lower edge is the first node of the particle that starts the r-th
    equal share of the particles (cell-sorted by the DEM, so the ranges carry about equal work);
    each range reads all the indices and skips the nodes it does not own.
    """
    n, m = index.shape
    c = values.shape[1]
    out = np.zeros((n_nodes, c))
    ranges = max(1, min(ranges, n))
    edge = np.empty(ranges + 1, np.int64)
    edge[0] = 0
    for r in range(1, ranges):
        edge[r] = min(max(index[(r * n) // ranges, 0], edge[r - 1]), n_nodes)
    edge[ranges] = n_nodes
    for r in prange(ranges):
        lo, hi = edge[r], edge[r + 1]
        if lo < hi:
            for i in range(n):
                for k in range(m):
                    node = index[i, k]
                    if lo <= node < hi:
                        w = weight[i, k]
                        if w != 0.0:
                            for j in range(c):
                                out[node, j] += w * values[i, j]
    return out


@njit(cache=True, parallel=True)
def gather(index, weight, field):
    """out[i] = sum_k weight[i, k] * field[index[i, k]]; field (n_nodes, C), out (N, C).

    Parallel over particles: each sums its own sub-points in a fixed order.
    """
    n, m = index.shape
    c = field.shape[1]
    out = np.zeros((n, c))
    for i in prange(n):
        for k in range(m):
            w = weight[i, k]
            if w != 0.0:
                node = index[i, k]
                for j in range(c):
                    out[i, j] += w * field[node, j]
    return out


@njit(cache=True, parallel=True)
def gather_faces(i0, w0, f0, i1, w1, f1, i2, w2, f2):
    """out[i, a] = sum_k w_a[i, k] * f_a[i_a[i, k]]: `gather` of three maps (i_a, w_a (N, M)) from
    the flat fields f_a in one pass, (N, 3), each sum in `gather`'s order."""
    n, m = i0.shape
    out = np.zeros((n, 3))
    for i in prange(n):
        for a in range(3):
            index, weight, field = (i0, w0, f0) if a == 0 else ((i1, w1, f1) if a == 1 else (i2, w2, f2))
            s = 0.0
            for k in range(m):
                w = weight[i, k]
                if w != 0.0:
                    s += w * field[index[i, k]]
            out[i, a] = s
    return out
