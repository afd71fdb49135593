"""Plane channels: laminar Poiseuille, 3D = 2D, and the k–ε log law with wall functions."""

import numpy as np

from tuyere.case import load_case
from tuyere.gas import GasGrid, GasSolver


def _case(*sets):
    return load_case("tiny", list(sets))


def test_laminar_channel_is_parabolic_within_one_percent():
    """Body-force-driven channel between walls at x = 0 and W, 20 cells across.

    Exact: w(x) = G x (W - x) / (2 μ). Discrete MAC with the wall half a cell
    from the first node is off by h²/W² = 0.25 % of the peak.
    """
    W, n, mu, G = 0.1, 20, 1e-3, 1.0
    case = _case('gas.turbulence="laminar"', f"gas.viscosity={mu}", "gas.density=1.0", "blast.velocity=0")
    grid = GasGrid.box((W, 0.01, 0.01), (n, 1, 1), ("wall", "periodic", "periodic"))
    solver = GasSolver(grid, case)
    state = solver.initial_state()
    force = np.zeros(grid.shape + (3,))
    force[..., 2] = G
    state, info = solver.run_until_steady(state, dt=0.5, tol=1e-4, sink_explicit=force, check_every=10)
    assert info["converged"]
    x = grid.centres()[0]
    exact = G * x * (W - x) / (2 * mu)
    w = state.u[2][:, 0, 0]
    assert np.abs(w - exact).max() / exact.max() < 0.01
    assert np.abs(state.u[0]).max() < 1e-12 and np.abs(state.u[1]).max() < 1e-12


def _floor_jet(nz, corrector="row-sum", correctors=2):
    """Floor jet into a box (turbulent, ε varying in x and y, z-invariant) after 15 steps on nz cells in z."""
    case = _case("blast.velocity=5.0", "blast.turbulence_intensity=0.05", f'gas.corrector="{corrector}"')
    inlet = np.zeros((8, 13, nz), bool)
    inlet[3:5, 0, :] = True
    grid = GasGrid.box((0.4, 0.6, 0.06), (8, 12, nz), ("wall", ("wall", "outlet"), "periodic"),
                       inlet_axis=1, inlet=inlet)
    rng = np.random.default_rng(0)
    e2 = 0.4 + 0.5 * rng.random((8, 12, 1))
    solver = GasSolver(grid, case)
    solver.N_CORRECTORS = correctors
    # tight solves: the test compares discretisations, not solver tolerances
    solver.MOMENTUM_RTOL = solver.PRESSURE_RTOL = solver.PRESSURE_RTOL_NONFINAL = solver.TURBULENCE_RTOL = 1e-12
    state = solver.initial_state(np.broadcast_to(e2, grid.shape))
    for _ in range(15):
        state = solver.step(state, 2e-3)
    return state


def test_three_dimensional_run_with_z_invariant_input_equals_2d():
    """The row-sum corrector: nz = 3 slices equal the nz = 1 run."""
    s2, s3 = _floor_jet(1), _floor_jet(3)
    for a in (0, 1):
        for k in range(3):
            np.testing.assert_allclose(s3.u[a][:, :, k], s2.u[a][:, :, 0], rtol=1e-7, atol=1e-9)
    assert np.abs(s3.u[2]).max() < 1e-9
    for name in ("p", "k", "epsilon_turb", "nu_t"):
        a2, a3 = getattr(s2, name), getattr(s3, name)
        np.testing.assert_allclose(a3, np.broadcast_to(a2, a3.shape), rtol=1e-7, atol=1e-9 * np.abs(a2).max())
    assert np.abs(s2.u[1]).max() > 1.0  # the jet did move


def test_diagonal_corrector_3d_equals_2d_but_for_the_splitting_error_the_correctors_remove():
    """The diagonal corrector divides the residual by a_P, which holds the z diffusion in 3D only: the
    z-invariant 3D run differs from the 2D one by the PISO splitting error, not the scheme.

    That difference is what the correctors leave of the residual; each is a contracting Jacobi sweep, so
    more correctors converge both runs to the same implicit step (measured: 3.6e-5, 9.4e-6, 1.1e-6 of the
    largest speed after 2, 3, 4 correctors). Asserted: small after two, and falling with every corrector.
    """
    gaps = []
    for n in (2, 3, 4):
        s2, s3 = _floor_jet(1, "diagonal", n), _floor_jet(3, "diagonal", n)
        speed = max(np.abs(s2.u[a]).max() for a in (0, 1))
        gaps.append(max(np.abs(s3.u[a] - s2.u[a]).max() for a in (0, 1)) / speed)
        assert np.abs(s3.u[2]).max() < 1e-9 * speed  # still no flow across the slices
    assert gaps[0] < 1e-4
    assert gaps[2] < gaps[1] < gaps[0]


def test_k_epsilon_channel_follows_the_log_law_at_the_first_cells():
    """Fully developed turbulent channel, half width h = 0.05 m, Re_τ = 3333, 20 cells across.

    u_τ comes from the force balance alone (τ_w = G h, independent of the
    model); u⁺ = w/u_τ at the first three cells (y⁺ = 167, 500, 833) within 5 %
    of ln(y⁺)/0.41 + 5.2.
    """
    W, n, rho, nu = 0.1, 20, 1.2, 1.5e-5
    u_tau = 1.0
    G = rho * u_tau**2 / (W / 2)
    case = _case(f"gas.density={rho}", f"gas.viscosity={nu * rho}", "blast.velocity=0")
    grid = GasGrid.box((W, 0.01, 0.01), (n, 1, 1), ("wall", "periodic", "periodic"))
    solver = GasSolver(grid, case)
    state = solver.initial_state(k=0.1, nu_t_ratio=100.0)
    force = np.zeros(grid.shape + (3,))
    force[..., 2] = G
    state, info = solver.run_until_steady(state, dt=0.02, tol=2e-3, max_steps=2000, sink_explicit=force)
    assert info["converged"]
    w = state.u[2][:, 0, 0]
    y = grid.centres()[0]
    yplus = y[:3] * u_tau / nu
    law = np.log(yplus) / 0.41 + 5.2
    uplus = w[:3] / u_tau
    assert np.all(np.abs(uplus - law) / law < 0.05), (uplus, law)
    np.testing.assert_allclose(w, w[::-1], rtol=1e-4)  # symmetric, to the steady criterion
