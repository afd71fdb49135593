"""Momentum exchange on the staggered gas faces: Newton's third law to round-off."""

import numpy as np
import pytest

from tuyere.case import load_case
from tuyere.coupling.exchange import (
    SOLVED_STATUSES, face_maps, face_pressure_gradient, face_sink, gas_velocity_at_particles,
)
from tuyere.gas import GasGrid


@pytest.fixture(scope="module")
def grid():
    return GasGrid.from_case(load_case("tiny"))


def random_bed(grid, n, seed=0):
    rng = np.random.default_rng(seed)
    lo = np.array([0.0, 0.0, 0.0]) + 0.01
    hi = np.array(grid.lengths) - 0.01
    pos = rng.uniform(lo, hi, size=(4 * n, 3))
    cell = np.floor(pos / np.array(grid.spacing)).astype(int)
    pos = pos[~grid.blocked[tuple(cell.T)]][:n]  # none inside the tuyere, where no sphere can be
    return pos, np.full(n, 0.01), rng


def test_weights_sum_to_one_and_skip_fixed_faces(grid):
    pos, rad, _ = random_bed(grid, 300)
    for a, m in enumerate(face_maps(pos, rad, grid)):
        status = grid.face_status(a).ravel()[m.index]
        assert np.all(m.weight[~np.isin(status, SOLVED_STATUSES)] == 0)
        assert np.allclose(m.weight.sum(axis=1), 1.0)


def test_drag_momentum_balance_to_round_off(grid):
    pos, rad, rng = random_bed(grid, 500, seed=3)
    maps = face_maps(pos, rad, grid)
    u = tuple(rng.normal(size=grid.face_shape(a)) * 10 for a in range(3))
    v = rng.normal(size=(500, 3))
    k = rng.uniform(0.01, 0.2, 500)
    sink = face_sink(maps, k, v, grid.cell_volume)
    force = k[:, None] * (gas_velocity_at_particles(maps, u) - v)   # on the particles, N
    given = np.array([np.sum(grid.cell_volume * (sink.source[a] - sink.coefficient[a] * u[a])) for a in range(3)])
    taken = force.sum(axis=0)
    assert np.allclose(given, -taken, rtol=0, atol=1e-12 * np.abs(force).sum())


def test_uniform_gas_velocity_is_seen_exactly(grid):
    pos, rad, _ = random_bed(grid, 100, seed=4)
    maps = face_maps(pos, rad, grid)
    u = tuple(np.full(grid.face_shape(a), 1.0 + a) for a in range(3))
    assert np.allclose(gas_velocity_at_particles(maps, u), [1.0, 2.0, 3.0])


def test_pressure_gradient_exact_on_linear_field(grid):
    xc, yc, zc = grid.centres()
    p = 3.0 * xc[:, None, None] - 7.0 * yc[None, :, None] + 0 * zc[None, None, :]
    g = face_pressure_gradient(grid, p)
    for a, want in enumerate((3.0, -7.0, 0.0)):
        solved = np.isin(grid.face_status(a), SOLVED_STATUSES)
        interior = solved.copy()
        if not grid.periodic(a):
            sl = [slice(None)] * 3
            sl[a] = -1
            interior[tuple(sl)] = False  # the outlet face has no cell beyond it
        assert np.allclose(g[a][interior], want)
