"""Time accuracy at large Courant numbers: a frozen bed whose void breathes.

The coupled runs take the gas step at ``gas.courant`` = 20 (paper-slot). The
scheme is backward Euler (first order in time) with implicit advection, drag
and turbulence, so it is stable there; this test measures how far such a step
is from a resolved one on the transient that matters to the coupling, a void in
front of the tip whose radius swings by ±50 % with a period of 0.1 s (the gas
sees ∂ε/∂t and a moving drag field), after a 20 ms blast ramp.
"""

import numpy as np
import pytest

from tuyere.case import load_case
from tuyere.errors import SimulationError
from tuyere.gas import GasGrid, GasSolver

PERIOD = 0.1
SAMPLES = np.round(np.arange(0.05, 0.1501, 0.01), 6)


def breathing_bed(grid, case, t):
    """ε: 0.4 in the bed (top at 0.45 m), 1 above and in a void of radius 0.08 (1 + 0.5 sin 2πt/T) m at the tip,
    with tanh edges ~3 cells wide so that ∂ε/∂t is smooth."""
    xc, yc = grid.centres()[:2]
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    radius = 0.08 * (1 + 0.5 * np.sin(2 * np.pi * t / PERIOD))
    bed = 0.5 * (1 - np.tanh((Y - 0.45) / 0.03))
    void = 0.5 * (1 - np.tanh((np.hypot(X - case.tuyere.protrusion, Y - case.tuyere.axis_height) - radius) / 0.03))
    return np.broadcast_to((1.0 - 0.6 * bed * (1 - void))[..., None], grid.shape).copy()


def ergun_coefficient(case, e, state):
    """β_Ergun everywhere (no ε < 0.8 cut-off as in `tuyere.cli.gas.ergun_coefficient`: the sink stays smooth
    as the void's edge moves through the cells)."""
    d, mu, rho = case.particles.diameter, case.gas.viscosity, case.gas.density
    speed = np.linalg.norm(state.cell_velocity(), axis=-1)
    return 150 * (1 - e) ** 2 * mu / (e * d * d) + 1.75 * (1 - e) * rho * speed / d


def history(courant, corrector="row-sum"):
    """Bed pressure drop (Pa) and outlet mass flow (kg/s) at SAMPLES, steps at Courant ``courant``."""
    case = load_case("tiny", [f"gas.courant={courant}", "blast.ramp_time=0.02", f'gas.corrector="{corrector}"'])
    grid = GasGrid.from_case(case)
    solver = GasSolver(grid, case)
    state = solver.initial_state(breathing_bed(grid, case, 0.0))
    out, steps = [], 0
    for t_sample in SAMPLES:
        while state.time < t_sample - 1e-12:
            # land on the sample in equal steps: a sliver of a step would kick the pressure
            left = t_sample - state.time
            dt = left / np.ceil(left / min(solver.time_step(state), left) - 1e-9)
            e = breathing_bed(grid, case, state.time + dt)
            state = solver.step(state, dt, void_fraction=e, sink_coefficient=ergun_coefficient(case, e, state))
            steps += 1
        out.append((solver.pressure_drop(state), solver.mass_flow(state)["outlet_kg_s"]))
    return np.array(out), steps


@pytest.mark.parametrize("corrector", ["row-sum", "diagonal"])
def test_courant_20_follows_a_resolved_breathing_void(corrector):
    """Both correctors (`gas.corrector`): the tip's void is full of drag-free gas at Courant ~20."""
    ref, n1 = history(1.0, corrector)
    half, n2 = history(2.0, corrector)
    four, n4 = history(4.0, corrector)
    big, n20 = history(20.0, corrector)
    scale = np.abs(ref).max(axis=0)

    def error(run):
        return np.abs(run - ref).max(axis=0) / scale

    e2, e4, e20 = error(half), error(four), error(big)
    print(f"{corrector}: steps {n1}/{n2}/{n4}/{n20}; max error (pressure drop, outflow) vs Courant 1: "
          f"Courant 2 {e2}, 4 {e4}, 20 {e20}")
    assert n4 < n1 / 3 and n20 < n4 / 3  # the large step is large
    # first order in time: with an error a C at Courant C, the differences from Courant 1 are
    # a, 3 a and 19 a for Courant 2, 4 and 20
    assert np.all((2.0 < e4 / e2) & (e4 / e2 < 4.0))
    assert np.all((12.0 < e20 / e2) & (e20 / e2 < 25.0))
    # so the resolved answer is within ~a of Courant 1, and Courant 20 is ~20 a from it: under 1 % and
    # (what docs/gas.md states for this transient) 6 % of the pressure drop and 3 % of the flow
    assert np.all(e2 < 0.01)
    assert e20[0] + e2[0] < 0.06 and e20[1] + e2[1] < 0.03


def test_settling_bed_pushes_its_gas_out_unless_the_rate_is_dropped():
    # e falls from 0.60 to 0.59 in 1 ms in a closed box 0.4 m tall: continuity
    # de/dt + div(e u) = 0 sends 0.01 / 1e-3 x 0.4 m = 4 m/s of superficial gas out at the top
    for rate, expected in ((True, 4.0), (False, 0.0)):
        case = load_case("tiny", ["blast.velocity=0", "gas.turbulence='laminar'",
                                  f"coupling.void_fraction_rate={str(rate).lower()}"])
        grid = GasGrid.box((0.2, 0.4, 0.04), (5, 10, 1))
        solver = GasSolver(grid, case)
        state = solver.step(solver.initial_state(np.full(grid.shape, 0.6)), 1e-3,
                            void_fraction=np.full(grid.shape, 0.59))
        outflow = 0.59 * state.u[1][:, -1, :]
        assert outflow.mean() == pytest.approx(expected, rel=1e-9, abs=1e-9)  # the displaced volume, all of it
        assert np.allclose(outflow, expected, rtol=1e-3, atol=1e-9)


def test_correctors_converge_over_the_diagonal_and_diverge_over_the_row_sum_in_free_gas():
    """One step at Courant 20 of tiny's jet into gas free of drag, with 1 to 8 PISO correctors.

    Each corrector relaxes the momentum residual the last pressure correction left. Over the
    diagonal a_P it is a Jacobi sweep, a contraction for the upwind M-matrix (factor ≤ (C + δ) /
    (1 + C + δ) per sweep, C and δ the cell's Courant and diffusion numbers). Over the row sum
    d = a_P - Σ a_nb, which free gas reduces to e V/dt, it is that sweep over-relaxed by a_P/d ≈ 1 + C:
    at Courant 20 it grows without bound, which is what made the jet in a void unsteady at Courant 20.
    """
    results = {}
    for corrector in ("row-sum", "diagonal"):
        case = load_case("tiny", ["gas.courant=4", f'gas.corrector="{corrector}"', 'gas.turbulence="laminar"'])
        grid = GasGrid.from_case(case)
        solver = GasSolver(grid, case)
        state = solver.initial_state(np.ones(grid.shape))
        for _ in range(60):
            state = solver.step(state, solver.time_step(state))
        dt = 5 * solver.time_step(state)  # Courant 20
        runs = {}
        for n in range(1, 9):
            solver.N_CORRECTORS = n
            try:
                u = solver.step(state, dt).u
                runs[n] = max(float(np.abs(c).max()) for c in u), u
            except SimulationError:
                runs[n] = (np.inf, None)
        results[corrector] = runs
    blast = 100.0  # tiny's blast velocity, m/s
    # the row sum: 8 correctors blow the jet up (the step fails or reaches many times the blast)
    assert results["row-sum"][8][0] > 10 * blast
    # the diagonal: bounded at any count, and each added corrector moves the step less than the last
    diag = results["diagonal"]
    assert all(diag[n][0] < 2 * blast for n in diag)
    change = [max(float(np.abs(a - b).max()) for a, b in zip(diag[n][1], diag[n + 1][1])) for n in range(1, 8)]
    assert all(later < earlier for earlier, later in zip(change, change[1:])), change
