"""Particle-to-cell mapping: gas volume fraction, interpolation, distribution.

Each sphere is represented by M sub-points of equal volume V_i / M (the
*divided* mapping; M = 1 at the centre is the paper's eq. 6). Cell c gets the
share w_ic = (sub-points of i in c) / M of particle i, and the same weights
serve three purposes, so that the coupling is consistent and conserves
momentum exactly:

- gas volume fraction  eps_c = max(1 - sum_i w_ic V_i / V_c, eps_min)
- gas quantity at a particle  phi_i = sum_c w_ic phi_c
- particle quantity to cells  Q_c = sum_i w_ic q_i

With cells only 1.1 diameters wide, the centre mapping jumps by a whole
particle volume when a centre crosses a face; the divided mapping moves at
most V_i / M across the face per sub-point, so eps varies smoothly. The
sub-point sets are registered in `tuyere.coupling.subpoints.MAPPINGS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from tuyere.coupling import _kernels
from tuyere.coupling.subpoints import MAPPINGS


@dataclass(frozen=True)
class CellGeometry:
    """A Cartesian cell grid: lower corner (3,) m, spacing (3,) m, shape (nx, ny, nz)."""

    origin: np.ndarray
    spacing: np.ndarray
    shape: tuple[int, int, int]
    periodic_z: bool = True

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.shape))

    @property
    def cell_volume(self) -> float:
        return float(np.prod(self.spacing))


@dataclass(frozen=True)
class GridMap:
    """Weights of each particle's sub-points on the nodes of a grid.

    ``index`` (N, M) flat node indices into ``shape``, ``weight`` (N, M) with
    each row summing to 1. `distribute` and `interpolate` use the same
    weights, so they are adjoint: sum_i q_i phi(x_i) = sum_c Q_c phi_c.
    """

    index: np.ndarray
    weight: np.ndarray
    shape: tuple[int, int, int]

    @property
    def n_nodes(self) -> int:
        return int(np.prod(self.shape))

    def distribute(self, values: np.ndarray) -> np.ndarray:
        """Per-node sums Q_c = sum_i w_ic q_i, shape ``shape`` (+ trailing)."""
        vals = np.ascontiguousarray(values, dtype=np.float64)
        out = _kernels.deposit(self.index, self.weight, vals.reshape(len(vals), -1), self.n_nodes,
                               numba.get_num_threads())
        return out.reshape(self.shape + vals.shape[1:])

    def interpolate(self, field: np.ndarray) -> np.ndarray:
        """phi_i = sum_c w_ic phi_c of a node field (shape ``shape`` (+ trailing))."""
        f = np.ascontiguousarray(field, dtype=np.float64)
        out = _kernels.gather(self.index, self.weight, f.reshape(self.n_nodes, -1))
        return out.reshape((self.index.shape[0],) + f.shape[3:])


def subpoint_index(position, radius, points, geometry: CellGeometry) -> np.ndarray:
    """Flat indices (N, M) of the cells of ``geometry`` holding the sub-points ``points`` (M, 3) of each sphere."""
    return _kernels.subpoint_index(
        np.ascontiguousarray(position, dtype=np.float64), np.ascontiguousarray(radius, dtype=np.float64), points,
        np.asarray(geometry.origin, dtype=np.float64), np.asarray(geometry.spacing, dtype=np.float64),
        np.asarray(geometry.shape, dtype=np.int64), np.array([False, False, geometry.periodic_z]))


def map_particles(position: np.ndarray, radius: np.ndarray, geometry: CellGeometry,
                  *, method: str = "divided") -> GridMap:
    """The cell `GridMap` of spheres at ``position`` (N, 3) m with ``radius`` (N,) m."""
    pts = MAPPINGS[method]()
    index = subpoint_index(position, radius, pts, geometry)
    return GridMap(index, np.full(index.shape, 1.0 / len(pts)), geometry.shape)


def void_fraction(cell_map: GridMap, volume: np.ndarray, cell_volume: float, *, floor: float = 0.0,
                  smoothing=None) -> np.ndarray:
    """Gas volume fraction per cell: eps_c = max(1 - phi_c, floor), phi_c = sum_i w_ic V_i / V_c.

    ``smoothing`` (e.g. `tuyere.coupling.smoothing.SolidSmoothing`) maps phi to
    a smoothed phi before the floor.
    """
    solid = cell_map.distribute(volume) / cell_volume
    if smoothing is not None:
        solid = smoothing(solid)
    return np.maximum(1.0 - solid, floor)
