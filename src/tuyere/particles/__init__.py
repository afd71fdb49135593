"""The particle engine: soft-sphere DEM (Hertz-Mindlin no-slip with damping,
Coulomb friction with contact history, constant-torque rolling resistance),
plane and box walls, periodic z, velocity Verlet, linked cells with a
cell-sorted half neighbour list; numba kernels in `_kernels`.

>>> from tuyere.case import load_case
>>> from tuyere.particles import pack, settle, bed_statistics
>>> case = load_case("tiny")
>>> state, info = settle(case)            # doctest: +SKIP
>>> bed_statistics(state, case)           # doctest: +SKIP
"""

from tuyere.particles.checkpoint import load_state, save_state
from tuyere.particles.packing import pack
from tuyere.particles.settle import bed_statistics, settle
from tuyere.particles.stability import rayleigh_time_step, stable_time_step
from tuyere.particles.state import ParticleState, kinetic_energy
from tuyere.particles.system import DEMSystem, Wall

__all__ = [
    "DEMSystem", "ParticleState", "Wall", "bed_statistics", "kinetic_energy", "load_state",
    "pack", "rayleigh_time_step", "save_state", "settle", "stable_time_step",
]
