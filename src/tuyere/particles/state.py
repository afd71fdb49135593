"""The particle state."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numba
import numpy as np


@dataclass(eq=False)
class ParticleState:
    """Spheres, their contacts and their neighbour list (float64, SI units).

    The arrays are updated in place by `DEMSystem.step`. Particles are kept in
    cell-sorted order: each neighbour-list build permutes every per-particle
    array (and the contact history) consistently; ``ids`` gives each row's
    original index (``pos[np.argsort(ids)]`` is the packing's order).

    Attributes
    ----------
    position : ndarray of shape (N, 3), m
        Centres. z is wrapped into the periodic slot at each list build, so it
        may lie up to skin/2 outside [z0, z0 + thickness) in between.
    velocity : ndarray of shape (N, 3), m/s
    angular_velocity : ndarray of shape (N, 3), rad/s
    radius : ndarray of shape (N,), m
    mass : ndarray of shape (N,), kg
    inertia : ndarray of shape (N,), kg m^2
        0.4 m R^2.
    force : ndarray of shape (N, 3), N
        Contact + gravity forces at the current positions (velocity Verlet
        keeps them for the next half kick; an external force is not included).
    torque : ndarray of shape (N, 3), N m
        Contact and rolling-resistance torques about the centres.
    ids : ndarray of shape (N,), int64
        Original index of each row.
    time : float, s
    step : int
        Steps taken since the packing.
    builds : int
        Neighbour-list builds so far.
    wall_shear : ndarray of shape (N, W, 3), m
        Tangential spring of each particle's contact with each wall.
    offsets : ndarray of shape (N + 1,), int64
        CSR row starts of the half neighbour list.
    neighbours : ndarray of shape (capacity,), int32
        Row i holds neighbours[offsets[i]:offsets[i+1]], all j > i.
    shear : ndarray of shape (capacity, 3), m
        Tangential spring of each listed pair (of i relative to j).
    reference_position : ndarray of shape (N, 3), m
        Positions at the last build; the list is rebuilt when a particle has
        moved more than skin/2 from here.
    wall_flags : ndarray of shape (N,), int64
        Bit w set: wall w was within skin of the particle at the last build.
    chunk : ndarray of shape (C + 1,), int64
        Row ranges of the C force chunks (balanced by pair count).
    span : ndarray of shape (C,), int64
        End of the index range chunk c writes forces to.
    list_built : bool
        False until the first build (a fresh state).
    """

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    force: np.ndarray
    torque: np.ndarray
    ids: np.ndarray
    wall_shear: np.ndarray
    offsets: np.ndarray
    neighbours: np.ndarray
    shear: np.ndarray
    reference_position: np.ndarray
    wall_flags: np.ndarray
    chunk: np.ndarray
    span: np.ndarray
    time: float = 0.0
    step: int = 0
    builds: int = 0
    list_built: bool = False

    @classmethod
    def create(cls, position, radius, density, *, velocity=None, angular_velocity=None, n_walls=0,
               capacity=None, chunks=None) -> ParticleState:
        """A fresh state: spheres at rest (unless given) with no contact history.

        Parameters
        ----------
        position : array_like of shape (N, 3), m
        radius : array_like of shape (N,), m
        density : float or array_like of shape (N,), kg/m^3
        velocity, angular_velocity : array_like of shape (N, 3), optional
        n_walls : int
            Walls of the system that will step this state.
        capacity : int, optional
            Initial neighbour-list capacity (pairs); grown when it overflows.
        chunks : int, optional
            Force chunks C (default: numba's thread count). Results are
            bit-for-bit reproducible for a given C, whatever the thread count.
        """
        pos = np.array(position, dtype=np.float64).reshape(-1, 3)
        n = pos.shape[0]
        rad = np.array(np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,)))
        rho = np.broadcast_to(np.asarray(density, dtype=np.float64), (n,))
        mass = 4.0 / 3.0 * math.pi * rad**3 * rho
        vec = lambda a: np.zeros((n, 3)) if a is None else np.array(a, dtype=np.float64).reshape(n, 3)
        nc = int(chunks or numba.get_num_threads())
        cap = int(capacity if capacity is not None else 8 * n + 16)
        return cls(
            position=pos, velocity=vec(velocity), angular_velocity=vec(angular_velocity), radius=rad,
            mass=mass, inertia=0.4 * mass * rad**2, force=np.zeros((n, 3)), torque=np.zeros((n, 3)),
            ids=np.arange(n, dtype=np.int64),
            wall_shear=np.zeros((n, n_walls, 3)), offsets=np.zeros(n + 1, np.int64),
            neighbours=np.zeros(cap, np.int32), shear=np.zeros((cap, 3)),
            reference_position=pos.copy(), wall_flags=np.zeros(n, np.int64),
            chunk=np.zeros(nc + 1, np.int64), span=np.zeros(nc, np.int64),
        )

    @property
    def count(self) -> int:
        return self.position.shape[0]

    @property
    def n_pairs(self) -> int:
        """Pairs in the neighbour list."""
        return int(self.offsets[-1])

    def copy(self) -> ParticleState:
        """A deep copy."""
        return ParticleState(**{f.name: (v.copy() if isinstance(v := getattr(self, f.name), np.ndarray) else v)
                                for f in fields(self)})

    def grow_list(self, needed: int) -> None:
        """Reallocate the neighbour list for at least ``needed`` pairs (x1.3),
        keeping the current list and its contact history."""
        cap = int(needed * 1.3) + 16
        nbr = np.zeros(cap, np.int32)
        shear = np.zeros((cap, 3))
        m = self.n_pairs
        nbr[:m] = self.neighbours[:m]
        shear[:m] = self.shear[:m]
        self.neighbours, self.shear = nbr, shear


def kinetic_energy(state: ParticleState) -> float:
    """Translational + rotational kinetic energy, J:
    sum 1/2 m |v|^2 + 1/2 I |omega|^2."""
    v2 = np.einsum("ij,ij->i", state.velocity, state.velocity)
    w2 = np.einsum("ij,ij->i", state.angular_velocity, state.angular_velocity)
    return float(0.5 * (state.mass @ v2 + state.inertia @ w2))
