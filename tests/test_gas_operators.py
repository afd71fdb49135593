"""Finite-volume operators and point interpolation, exact on linear fields."""

import numpy as np
import pytest

from tuyere.gas import GasGrid
from tuyere.gas import _kernels as K
from tuyere.gas.operators import divergence, face_average, gradient


@pytest.fixture
def grid():
    return GasGrid.box((0.6, 1.0, 0.3), (6, 10, 5), ("wall", ("wall", "outlet"), "periodic"))


def linear(x, y, z):
    return 2.0 + 3.0 * x - 1.5 * y + 0.5 * z


def test_gradient_of_linear_field_is_exact_on_interior_faces(grid):
    X, Y, Z = np.meshgrid(*grid.centres(), indexing="ij")
    gx, gy, gz = gradient(grid, linear(X, Y, 0 * Z))
    np.testing.assert_allclose(gx[1:-1], 3.0, rtol=1e-12)
    np.testing.assert_allclose(gy[:, 1:-1], -1.5, rtol=1e-12)
    np.testing.assert_allclose(gz, 0.0, atol=1e-12)  # periodic axis, field constant in z
    assert np.all(gx[0] == 0) and np.all(gx[-1] == 0)


def test_divergence_of_linear_face_field_is_exact(grid):
    # F = (a x, b y, 0) sampled at the face centres: div = a + b in every cell
    fx = np.broadcast_to(4.0 * grid.face_centres(0)[0][:, None, None], grid.face_shape(0))
    fy = np.broadcast_to(-2.5 * grid.face_centres(1)[1][None, :, None], grid.face_shape(1))
    fz = np.zeros(grid.face_shape(2))
    np.testing.assert_allclose(divergence(grid, (fx, fy, fz)), 1.5, rtol=1e-12)


def test_face_average_of_linear_field_is_exact_inside(grid):
    X, Y, Z = np.meshgrid(*grid.centres(), indexing="ij")
    ex, ey, _ = face_average(grid, linear(X, Y, 0 * Z))
    xf = grid.face_centres(0)
    Xf, Yf, _ = np.meshgrid(*xf, indexing="ij")
    np.testing.assert_allclose(ex[1:-1], linear(Xf, Yf, 0)[1:-1], rtol=1e-12)


def test_pressure_term_of_linear_field_is_exact_on_every_open_face(grid):
    """-w ∂P/∂x_a (the momentum's pressure term): exact for a linear P, on the outlet faces too when the
    outlet pressure is P's value there, half a cell above the last cell; 0 on fixed faces."""
    X, Y, Z = np.meshgrid(*grid.centres(), indexing="ij")
    p = linear(X, Y, 0 * Z)
    for a, slope in enumerate((3.0, -1.5, 0.0)):
        st = grid.face_status(a)
        w = 0.5 + np.random.default_rng(a).random(grid.face_shape(a))
        t = np.empty(grid.face_shape(a))
        outlet = grid.bc[a][1] == K.OUTLET
        K.pressure_term(p, w, st, a, grid.periodic(a), outlet, grid.spacing[a], 0.0, t)
        assert (st == K.SOLVED).any()
        np.testing.assert_allclose(t[st == K.SOLVED], (-w * slope)[st == K.SOLVED], rtol=1e-12, atol=1e-12)
        assert np.all(t[st == K.FIXED] == 0.0)
        if outlet:  # the top faces (a = 1), one x column at a time: p_out = P(x, y = 1)
            for i, x in enumerate(grid.centres()[0]):
                K.pressure_term(p, w, st, a, False, True, grid.spacing[a], linear(x, 1.0, 0.0), t)
                assert np.all(st[i, -1, :] == K.OUTFLOW)
                np.testing.assert_allclose(t[i, -1, :], -w[i, -1, :] * slope, rtol=1e-12)


def test_face_kernels_compile_one_layout_for_every_axis(grid):
    """The face status and face average run in each axis's contiguous frame: axes 1 and 2 add no strided
    ('A') specialisation to the first run's compile, and the values are those of the strided frames."""
    for a in range(3):
        st = grid.face_status(a)
        f = face_average(grid, np.arange(np.prod(grid.shape), dtype=float).reshape(grid.shape))[a]
        assert st.flags.c_contiguous and f.flags.c_contiguous and st.shape == f.shape == grid.face_shape(a)
        strided = np.zeros(grid.face_shape(a), np.int8)
        K.face_status.py_func(np.moveaxis(strided, a, 0), np.moveaxis(grid.blocked, a, 0), *grid.bc[a])
        if a == grid.inlet_axis and grid.inlet is not None:
            strided[grid.inlet] = 1
        assert np.array_equal(st, strided)
    for kernel in (K.face_status, K.face_average):
        assert all(arg.layout == "C" for sig in kernel.signatures for arg in sig if hasattr(arg, "layout"))
