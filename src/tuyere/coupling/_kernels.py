"""Compiled kernels of the particle-to-grid mapping (private; see void_fraction.py, exchange.py)."""

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _wrap(i, n, periodic):
    """An index along one axis wrapped (periodic) or clamped into [0, n)."""
    if periodic:
        return i % n
    return min(max(i, 0), n - 1)


@njit(cache=True, inline="always")
def _scaled(position, radius, unit_points, origin, spacing, i, k, a):
    """q = (x - origin) / spacing along axis a of sub-point k of particle i, x = position + radius * point."""
    return (position[i, a] + radius[i] * unit_points[k, a] - origin[a]) / spacing[a]


@njit(cache=True, parallel=True)
def subpoint_index(position, radius, unit_points, origin, spacing, shape, periodic):
    """Flat index of the cell of ``shape`` holding every sub-point of every particle, (N, M).

    Sub-point k of particle i sits at ``position[i] + radius[i] * unit_points[k]``; along
    an axis its cell is floor((x - origin) / spacing), clamped to the grid or, where
    ``periodic``, wrapped.
    """
    n, m = position.shape[0], unit_points.shape[0]
    n0, n1, n2 = shape[0], shape[1], shape[2]
    out = np.empty((n, m), dtype=np.int64)
    for i in prange(n):  # a particle writes only its own row
        for k in range(m):
            i0 = _wrap(int(np.floor(_scaled(position, radius, unit_points, origin, spacing, i, k, 0))), n0, periodic[0])
            i1 = _wrap(int(np.floor(_scaled(position, radius, unit_points, origin, spacing, i, k, 1))), n1, periodic[1])
            i2 = _wrap(int(np.floor(_scaled(position, radius, unit_points, origin, spacing, i, k, 2))), n2, periodic[2])
            out[i, k] = (i0 * n1 + i1) * n2 + i2
    return out


@njit(cache=True, parallel=True)
def staggered_subpoint_index(position, radius, unit_points, origin, spacing, shape, periodic, cell_periodic,
                             x, y, z, cells):
    """The sub-points' flat indices on the three face grids and the cells of a staggered grid,
    into the (N, M) int64 arrays x, y, z (the faces normal to each axis) and cells.

    The cells are `subpoint_index`'s (``cell_periodic``). Along axis a the nearest face is
    floor(q + 0.5), q = (x - origin) / spacing; the face grid normal to a has shape[a] + 1
    faces along a (shape[a] where ``periodic[a]``) and the cells' count along the others, and
    clamps or wraps as ``periodic``. q is computed once for the four grids.
    """
    n, m = position.shape[0], unit_points.shape[0]
    n0, n1, n2 = shape[0], shape[1], shape[2]
    p0, p1, p2 = periodic[0], periodic[1], periodic[2]
    f0, f1, f2 = n0 + (0 if p0 else 1), n1 + (0 if p1 else 1), n2 + (0 if p2 else 1)
    for i in prange(n):  # a particle writes only its own rows
        for k in range(m):
            q0 = _scaled(position, radius, unit_points, origin, spacing, i, k, 0)
            q1 = _scaled(position, radius, unit_points, origin, spacing, i, k, 1)
            q2 = _scaled(position, radius, unit_points, origin, spacing, i, k, 2)
            c0, c1, c2 = int(np.floor(q0)), int(np.floor(q1)), int(np.floor(q2))
            cells[i, k] = ((_wrap(c0, n0, cell_periodic[0]) * n1 + _wrap(c1, n1, cell_periodic[1])) * n2
                           + _wrap(c2, n2, cell_periodic[2]))
            a0, a1, a2 = _wrap(c0, n0, p0), _wrap(c1, n1, p1), _wrap(c2, n2, p2)
            x[i, k] = (_wrap(int(np.floor(q0 + 0.5)), f0, p0) * n1 + a1) * n2 + a2
            y[i, k] = (a0 * f1 + _wrap(int(np.floor(q1 + 0.5)), f1, p1)) * n2 + a2
            z[i, k] = (a0 * n1 + a1) * f2 + _wrap(int(np.floor(q2 + 0.5)), f2, p2)


@njit(cache=True, parallel=True)
def face_weights(index_x, index_y, index_z, solved, wx, wy, wz):
    """Weights of the sub-points on the faces the gas solves, into the (N, M) arrays wx, wy, wz,
    of the indices of `staggered_subpoint_index` and the flags ``solved`` (3, F): on grid a,
    1/count of a sphere's solved sub-points on each, 0 on the others (all 0 when none is solved).

    Its own kernel: in the index loop (or in a second loop beside it, which numba fuses with
    the first) it made that loop three times slower.
    """
    n, m = index_x.shape
    for i in prange(n):  # a particle writes only its own rows
        for a in range(3):
            index, weight = (index_x, wx) if a == 0 else ((index_y, wy) if a == 1 else (index_z, wz))
            count = 0
            for k in range(m):
                if solved[a, index[i, k]]:
                    count += 1
            w = 1.0 / count if count > 0 else 0.0
            for k in range(m):
                weight[i, k] = w if solved[a, index[i, k]] else 0.0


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
