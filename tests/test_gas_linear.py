"""The compiled BiCGSTAB (tuyere.gas.linear): its two tests of convergence."""

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from tuyere.gas import linear


def decaying_scalar_step(n=120):
    """One implicit upwind step of a scalar advected at Courant 20 through n cells and decaying
    (rate 0.25 of the flow per cell, as ε_t behind the jet): an M-matrix with b ≥ 0 whose answer
    spans ten decades. Returns A, b, the previous values and the exact answer."""
    F, D, c_dt = 1.0, 0.02, 0.05  # flow, diffusion, V/dt per cell
    diag = np.full(n, c_dt + F + 2 * D + 0.25)
    diag[-1] -= D  # zero gradient at the end
    A = sp.diags([np.full(n - 1, -(F + D)), diag, np.full(n - 1, -D)], [-1, 0, 1], format="csr")
    old = 1e3 * np.exp(-0.2 * np.arange(n))
    b = c_dt * old
    b[0] += (F + D) * 1e3  # the inflow value
    return A, b, old, spsolve(A.tocsc(), b)


def test_cell_by_cell_criterion_bounds_every_cells_relative_error():
    """|r_i|/a_ii <= rtol x_i everywhere gives |x_i - x*_i| <= rtol κ x*_i with κ = max a_jj x*_j / b_j
    (an M-matrix with b >= 0: A⁻¹ D x* <= κ x*); the test in norm leaves the small values wrong."""
    A, b, old, exact = decaying_scalar_step()
    assert exact.max() / exact.min() > 1e10
    kappa = np.max(A.diagonal() * exact / b)
    rtol = 1e-6
    x, it, ok = linear.solve(A, b, old, rtol, floor=1e-30)
    assert ok
    assert np.max(np.abs(x - exact) / exact) <= rtol * kappa
    x, it, ok = linear.solve(A, b, old, rtol)  # ||r|| <= rtol ||b||: the large values dominate the norm
    assert ok and np.linalg.norm(b - A @ x) <= rtol * np.linalg.norm(b)
    assert np.max(np.abs(x - exact) / exact) > 1e-3


def test_floor_is_the_smallest_value_judged():
    """Values under ``floor`` count as ``floor``: |x_i - x*_i| <= rtol (κ x*_i + κ_1 floor), with
    κ_1 = max a_jj / (A 1)_j the same bound for the constant vector (rows dominant by the time and decay
    terms), and fewer iterations than judging every cell by its own value."""
    A, b, old, exact = decaying_scalar_step()
    kappa = np.max(A.diagonal() * exact / b)
    kappa_1 = np.max(A.diagonal() / (A @ np.ones(A.shape[0])))
    _, it_all, _ = linear.solve(A, b, old, 1e-6, floor=1e-30)
    floor = 1.0
    x, it, ok = linear.solve(A, b, old, 1e-6, floor=floor)
    assert ok and it < it_all
    assert np.all(np.abs(x - exact) <= 1e-6 * (kappa * exact + kappa_1 * floor))


def test_non_finite_right_hand_side_does_not_converge():
    A, b, old, _ = decaying_scalar_step(20)
    b[5] = np.nan
    for floor in (None, 1e-10):
        x, it, ok = linear.solve(A, b, old, 1e-6, floor=floor)
        assert not ok
