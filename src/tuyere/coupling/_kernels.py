"""Compiled kernels of the particle-to-grid mapping (private; see void_fraction.py, exchange.py)."""

import numpy as np
from numba import njit, prange


@njit(cache=True)
def _index(x, origin, spacing, n, shift, periodic):
    """Index along one axis of the point x: cells (shift 0) or nearest faces (shift 0.5)."""
    i = int(np.floor((x - origin) / spacing + shift))
    if periodic:
        return i % n
    return min(max(i, 0), n - 1)


@njit(cache=True, parallel=True)
def subpoint_index(position, radius, unit_points, origin, spacing, shape, shift, periodic):
    """Flat index into a grid of ``shape`` of every sub-point of every particle, (N, M).

    Sub-point k of particle i sits at ``position[i] + radius[i] * unit_points[k]``.
    Along axis a the index is floor((x - origin) / spacing + shift[a]): shift 0
    gives the cell holding the point, 0.5 the nearest face. Non-periodic axes
    clamp to the grid, periodic ones wrap.
    """
    n, m = position.shape[0], unit_points.shape[0]
    out = np.empty((n, m), dtype=np.int64)
    for i in prange(n):  # a particle writes only its own row
        for k in range(m):
            flat = 0
            for a in range(3):
                x = position[i, a] + radius[i] * unit_points[k, a]
                flat = flat * shape[a] + _index(x, origin[a], spacing[a], shape[a], shift[a], periodic[a])
            out[i, k] = flat
    return out


@njit(cache=True, parallel=True)
def face_weights(index, solved):
    """Weights of the sub-points on the faces the gas solves: 1/count of a sphere's solved
    sub-points on each, 0 on the others (all 0 when none is solved); index (N, M), solved (n_faces,)."""
    n, m = index.shape
    out = np.zeros((n, m))
    for i in prange(n):  # a particle writes only its own row
        count = 0
        for k in range(m):
            if solved[index[i, k]]:
                count += 1
        if count > 0:
            w = 1.0 / count
            for k in range(m):
                if solved[index[i, k]]:
                    out[i, k] = w
    return out


@njit(cache=True)
def deposit(index, weight, values, n_nodes):
    """out[index[i, k]] += weight[i, k] * values[i]; values (N, C), out (n_nodes, C).

    Serial on purpose: the scatter is race-free and its order fixed, so the
    result is reproducible to the bit.
    """
    n, m = index.shape
    c = values.shape[1]
    out = np.zeros((n_nodes, c))
    for i in range(n):
        for k in range(m):
            w = weight[i, k]
            if w != 0.0:
                node = index[i, k]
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
