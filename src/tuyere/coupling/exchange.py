"""Momentum exchange between the particles and the staggered gas velocity.

The gas velocity component u_a lives on the faces normal to axis a. Each
sphere's sub-points (the *divided* mapping of `void_fraction`) are assigned to
the nearest face of each component; sub-points on faces the gas does not
solve (walls, the tuyere, the inlet) get no weight and the row is renormalised,
so every particle's weights still sum to 1. With those weights w_if:

- gas velocity at a particle      u_a,i = sum_f w_if u_a,f
- drag on a particle              F_i = K_i (u_i - v_i)       (K_i in kg/s)
- sink on the gas face f          V_f S_f = sum_i w_if K_i (v_a,i - u_a,f)

The gas takes S_f = Kv_f - K_f u_f implicitly (K_f on its diagonal), and
sum_f V S_f = -sum_i F_a,i exactly, because `distribute` and `interpolate`
are adjoint: Newton's third law holds to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tuyere.coupling import _kernels
from tuyere.coupling.subpoints import MAPPINGS
from tuyere.coupling.void_fraction import GridMap

SOLVED_STATUSES = (0, 2)  # the gas's SOLVED and OUTFLOW faces


def face_maps(position: np.ndarray, radius: np.ndarray, grid, *, method: str = "divided") -> tuple[GridMap, ...]:
    """One `GridMap` per velocity component on the faces of a `tuyere.gas.GasGrid`."""
    return particle_maps(position, radius, grid, method=method)[1]


class MapBuffers:
    """The arrays of `particle_maps`, kept from one call to the next.

    The maps of a bed are four (N, M) index and four weight arrays, ~80 MB on the cold model's
    43 000 spheres; fresh ones each coupling step cost the page faults of memory that the
    allocator had handed back to the system, which tripled the maps' time there.
    """

    def __init__(self):
        self._arrays = None

    def arrays(self, n: int, m: int) -> tuple:
        """Index arrays (x, y, z, cells), int64, and weight arrays (x, y, z, cells), float64, all (n, m);
        the cell weights hold 1/m."""
        if self._arrays is None or self._arrays[0].shape != (n, m):
            index = tuple(np.empty((n, m), np.int64) for _ in range(4))
            weight = tuple(np.empty((n, m)) for _ in range(3)) + (np.full((n, m), 1.0 / m),)
            self._arrays = index + weight
        return self._arrays


def particle_maps(position: np.ndarray, radius: np.ndarray, grid, *, method: str = "divided",
                  buffers: MapBuffers | None = None):
    """The cell map (`tuyere.coupling.void_fraction.map_particles` on ``grid``'s cells) and the three
    face maps (`face_maps`) of the spheres, from one pass over their sub-points: ``(cell_map, face_maps)``.

    With ``buffers``, the maps live in its arrays, which the next call with them overwrites.
    """
    pts = MAPPINGS[method]()
    arrays = (buffers or MapBuffers()).arrays(len(radius), len(pts))
    index, weight = arrays[:4], arrays[4:]
    _kernels.staggered_subpoint_index(
        np.ascontiguousarray(position, dtype=np.float64), np.ascontiguousarray(radius, dtype=np.float64), pts,
        np.asarray(grid.origin, dtype=np.float64), np.asarray(grid.spacing, dtype=np.float64),
        np.asarray(grid.shape, dtype=np.int64), np.array([grid.periodic(a) for a in range(3)]),
        np.array([False, False, grid.periodic(2)]), *index)
    shape = [grid.face_shape(a) for a in range(3)]
    solved = np.zeros((3, max(int(np.prod(s)) for s in shape)), np.bool_)
    for a in range(3):
        flags = np.isin(grid.face_status(a).ravel(), SOLVED_STATUSES)
        solved[a, :len(flags)] = flags
    # a sphere with every sub-point on fixed faces gets all-zero weights: it neither
    # feels nor moves the gas along that axis (both sides agree, so momentum still balances)
    _kernels.face_weights(*index[:3], solved, *weight[:3])
    return GridMap(index[3], weight[3], grid.shape), tuple(GridMap(index[a], weight[a], shape[a]) for a in range(3))


@dataclass(frozen=True)
class FaceSink:
    """The drag sink on the gas faces: S_f = source_f - coefficient_f u_f.

    coefficient : tuple of 3 ndarrays, face shapes, kg/m^3/s
    source : tuple of 3 ndarrays, face shapes, N/m^3 (sum_i w_if K_i v_i / V)
    """

    coefficient: tuple
    source: tuple


def gas_velocity_at_particles(maps: tuple[GridMap, ...], u_faces) -> np.ndarray:
    """(N, 3) gas velocity at the particles from the face components, m/s (one compiled pass)."""
    args = []
    for m, u in zip(maps, u_faces):
        args += [m.index, m.weight, np.ascontiguousarray(u, dtype=np.float64).ravel()]
    return _kernels.gather_faces(*args)


def face_sink(maps: tuple[GridMap, ...], drag_coefficient: np.ndarray, velocity: np.ndarray,
              cell_volume: float) -> FaceSink:
    """The sink the particles (coefficients K_i kg/s, velocities v_i m/s) put on the gas faces."""
    both = [maps[a].distribute(np.column_stack([drag_coefficient, drag_coefficient * velocity[:, a]])) / cell_volume
            for a in range(3)]  # one pass over each map's sub-points for K_i and K_i v_i
    return FaceSink(tuple(np.ascontiguousarray(x[..., 0]) for x in both),
                    tuple(np.ascontiguousarray(x[..., 1]) for x in both))


def face_pressure_gradient(grid, p: np.ndarray) -> tuple:
    """dp/dx_a on the faces normal to a, Pa/m.

    Zero on faces the gas does not solve and on the outlet face (no cell
    beyond it; the bed never reaches the top of the slot).
    """
    out = []
    for a in range(3):
        h = grid.spacing[a]
        g = np.zeros(grid.face_shape(a))
        if grid.periodic(a):
            g[...] = (p - np.roll(p, 1, axis=a)) / h
        else:
            inner = [slice(None)] * 3
            inner[a] = slice(1, -1)
            g[tuple(inner)] = np.diff(p, axis=a) / h
        g[~np.isin(grid.face_status(a), SOLVED_STATUSES)] = 0.0
        out.append(g)
    return tuple(out)
