"""Diffusion smoothing of the solid volume fraction (CFDEMcoupling's constDiffSmoothing).

The mapped solid fraction phi = 1 - eps of the cells is replaced by the
solution of one implicit diffusion step

    (I - L^2 lap_h) phi_s = phi

with L the smoothing length, m, and lap_h the 7-point Laplacian of the gas
cells with no flux through walls, the outlet and the tuyere's blocked cells
(periodic where the grid is). A point of solid spreads over ~L; the total
solid volume sum_c phi_c V_c is kept to round-off, and a uniform field is
left as it is. It damps the jump a sphere makes in eps when its centre
crosses a face of cells not much wider than the sphere (the centre mapping on
the paper's 1.1-diameter cells): the jump reaches the gas as a continuity
source d eps / dt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def _neighbour_links(grid):
    """(i, j, weight) of the cell pairs that exchange solid: open faces between open cells."""
    index = np.arange(grid.cells).reshape(grid.shape)
    rows, cols, weights = [], [], []
    for axis in range(3):
        n = grid.shape[axis]
        if n == 1:
            continue
        link = ~grid.blocked & np.roll(~grid.blocked, -1, axis=axis)  # cell and its +axis neighbour open
        if not grid.periodic(axis):  # the last cell's roll wraps to the first: no face there
            edge = [slice(None)] * 3
            edge[axis] = n - 1
            link[tuple(edge)] = False
        rows.append(index[link])
        cols.append(np.roll(index, -1, axis=axis)[link])
        weights.append(np.full(int(link.sum()), 1.0 / grid.spacing[axis] ** 2))
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(weights)


@dataclass(frozen=True)
class SolidSmoothing:
    """The factorised operator I - L^2 lap_h of a grid; call it on a solid-fraction field."""

    length: float
    shape: tuple[int, int, int]
    solve: object

    @classmethod
    def of_grid(cls, grid, length: float) -> "SolidSmoothing":
        """Build and factorise (sparse LU) the operator of ``grid`` for smoothing length ``length``, m."""
        i, j, w = _neighbour_links(grid)
        n = grid.cells
        lap = sp.coo_matrix((np.concatenate([w, w]), (np.concatenate([i, j]), np.concatenate([j, i]))),
                            shape=(n, n)).tocsr()
        lap = lap - sp.diags(np.asarray(lap.sum(axis=1)).ravel())
        op = (sp.identity(n, format="csc") - length**2 * lap).tocsc()
        return cls(float(length), tuple(grid.shape), spla.factorized(op))

    def __call__(self, solid: np.ndarray) -> np.ndarray:
        """phi_s, the smoothed solid fraction of the cells (shape ``shape``)."""
        return self.solve(np.ravel(np.asarray(solid, dtype=np.float64))).reshape(self.shape)
