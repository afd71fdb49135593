"""Finite-volume operators on the staggered grid (cell ↔ face)."""

from __future__ import annotations

import numpy as np

from tuyere.gas import _kernels as K


def _frame(a, arr):
    return np.ascontiguousarray(np.moveaxis(arr, a, 0))


def face_average(grid, cell) -> tuple:
    """Per axis, the mean of the unblocked cells on both sides of each face.

    Boundary faces take their one cell; a face between two blocked cells gets 1.
    Returns three arrays of shapes ``grid.face_shape(a)``.
    """
    cell = np.asarray(cell, float)
    return tuple(face_average_axis(grid, cell, a) for a in range(3))


def gradient(grid, p) -> tuple:
    """∂p/∂x_a at the faces normal to a: (p_R - p_L)/h_a; 0 on boundary faces.

    Exact for a field linear in x_a (away from non-periodic ends).
    """
    p = np.asarray(p, float)
    out = []
    for a in range(3):
        h = grid.spacing[a]
        if grid.periodic(a):
            out.append((p - np.roll(p, 1, axis=a)) / h)
        else:
            g = np.zeros(grid.face_shape(a))
            sl = [slice(None)] * 3
            sl[a] = slice(1, -1)
            g[tuple(sl)] = np.diff(p, axis=a) / h
            out.append(g)
    return tuple(out)


def divergence(grid, faces) -> np.ndarray:
    """Σ_a (F_a,high - F_a,low)/h_a per cell: the net outflow per unit volume of face values ``faces``."""
    out = np.zeros(grid.shape)
    for a, f in enumerate(faces):
        d = np.roll(f, -1, axis=a) - f if grid.periodic(a) else np.diff(f, axis=a)
        out += d / grid.spacing[a]
    return out


def face_average_axis(grid, cell, axis: int) -> np.ndarray:
    """`face_average` along one axis only, shape ``grid.face_shape(axis)``."""
    shape = grid.face_shape(axis)
    f = np.empty((shape[axis],) + tuple(n for a, n in enumerate(shape) if a != axis))  # the contiguous frame
    K.face_average(_frame(axis, np.asarray(cell, float)), _frame(axis, grid.blocked), grid.periodic(axis), f)
    return np.ascontiguousarray(np.moveaxis(f, 0, axis))
