"""Particle-to-cell mapping and drag laws, against values worked out by hand."""

import numpy as np
import pytest

from tuyere.coupling.drag import DRAG_LAWS, ergun, gidaspow, particle_drag_coefficient, wen_yu
from tuyere.coupling.subpoints import MAPPINGS, divided_points
from tuyere.coupling.void_fraction import CellGeometry, map_particles, void_fraction

GEOM = CellGeometry(np.zeros(3), np.full(3, 0.044), (6, 5, 4))


def test_divided_points_have_equal_volume_and_centre():
    pts = divided_points()
    r = np.linalg.norm(pts, axis=1)
    assert len(pts) == 30 and r.max() < 1
    # second moment of a uniform ball: <r^2> = 3/5 R^2
    assert np.mean(r**2) == pytest.approx(0.6, rel=0.03)
    assert np.linalg.norm(pts.mean(axis=0)) < 1e-2


@pytest.mark.parametrize("method", sorted(MAPPINGS))
def test_volume_is_conserved(method):
    rng = np.random.default_rng(0)
    n = 60  # loose enough that no cell is over-full
    pos = rng.uniform([0.03, 0.03, 0.0], [0.23, 0.19, 0.176], size=(n, 3))
    rad = rng.uniform(0.01, 0.02, n)
    vol = 4 / 3 * np.pi * rad**3
    cmap = map_particles(pos, rad, GEOM, method=method)
    eps = void_fraction(cmap, vol, GEOM.cell_volume)
    assert eps.min() > 0
    assert np.sum((1 - eps) * GEOM.cell_volume) == pytest.approx(vol.sum(), rel=1e-12)


def test_sphere_on_a_face_splits_in_half():
    # a sphere centred on the face x = 0.088 between cells ix = 1 and 2
    pos = np.array([[0.088, 0.066, 0.066]])
    cmap = map_particles(pos, np.array([0.02]), GEOM, method="divided")
    share = cmap.distribute(np.array([1.0]))
    assert share[1].sum() == pytest.approx(0.5, abs=1 / 30)
    assert share[2].sum() == pytest.approx(0.5, abs=1 / 30)
    centre = map_particles(pos, np.array([0.02]), GEOM, method="centre").distribute(np.array([1.0]))
    assert centre[2].sum() == 1.0  # the whole sphere jumps to one side


def test_divided_mapping_is_smooth_across_a_face():
    xs = np.linspace(0.07, 0.106, 200)
    pos = np.column_stack([xs, np.full_like(xs, 0.066), np.full_like(xs, 0.066)])
    rad = np.full(len(xs), 0.02)
    cmap = map_particles(pos, rad, GEOM, method="divided")
    in_left = np.array([np.isin(c, np.flatnonzero(np.arange(GEOM.n_cells) // (5 * 4) == 1)).mean() for c in cmap.index])
    # the share moves across the face in many small steps (a sub-point or two at a time),
    # where the centre mapping jumps by the whole sphere at once
    steps = np.abs(np.diff(in_left))
    assert steps.max() <= 2 / 30 + 1e-12
    assert len(np.unique(in_left)) >= 20
    assert in_left[0] > 0.9 and in_left[-1] < 0.1


def test_periodic_z_wraps_subpoints():
    pos = np.array([[0.066, 0.066, 0.001]])  # touches z = 0
    cmap = map_particles(pos, np.array([0.02]), GEOM)
    share = cmap.distribute(np.array([1.0]))
    assert share[:, :, 3].sum() > 0.2  # the part below z = 0 is in the top layer
    assert share.sum() == pytest.approx(1.0)


@pytest.mark.parametrize("method", MAPPINGS)
def test_every_mapping_keeps_the_sphere_inside_and_its_centroid(method):
    pts = MAPPINGS[method]()
    assert pts.ndim == 2 and pts.shape[1] == 3 and len(pts) >= 1
    assert np.linalg.norm(pts, axis=1).max() < 1  # every sub-point inside the sphere
    assert np.linalg.norm(pts.mean(axis=0)) < 1e-2  # the mapped volume's centroid is the centre


@pytest.mark.parametrize("method", MAPPINGS)
def test_interpolate_is_exact_on_constants_and_adjoint_to_distribute(method):
    rng = np.random.default_rng(1)
    pos = rng.uniform([0.03, 0.03, 0.0], [0.23, 0.19, 0.176], size=(50, 3))
    rad = np.full(50, 0.02)
    cmap = map_particles(pos, rad, GEOM, method=method)
    assert np.allclose(cmap.interpolate(np.full(GEOM.shape, 3.5)), 3.5)
    # sum_i q_i phi(x_i) = sum_c Q_c phi_c: the same weights both ways
    q = rng.normal(size=50)
    phi = rng.normal(size=GEOM.shape)
    assert np.dot(q, cmap.interpolate(phi)) == pytest.approx(np.sum(cmap.distribute(q) * phi), rel=1e-12)
    u = rng.normal(size=GEOM.shape + (3,))
    assert cmap.interpolate(u).shape == (50, 3)


def test_void_fraction_floor():
    pos = np.array([[0.066, 0.066, 0.066]] * 20)  # twenty spheres on one spot
    cmap = map_particles(pos, np.full(20, 0.02), GEOM)
    eps = void_fraction(cmap, np.full(20, 4 / 3 * np.pi * 0.02**3), GEOM.cell_volume, floor=0.3)
    assert eps.min() == 0.3


def test_ergun_by_hand():
    # eps = 0.4, d = 0.04, |u - v| = 1, rho = 0.716, mu = 1.88e-5
    expected = 150 * 0.36 * 1.88e-5 / (0.4 * 0.0016) + 1.75 * 0.6 * 0.716 * 1 / 0.04
    assert ergun(0.4, 1.0, 0.04, 0.716, 1.88e-5) == pytest.approx(expected, rel=1e-14)
    assert gidaspow(0.4, 1.0, 0.04, 0.716, 1.88e-5) == pytest.approx(expected, rel=1e-14)


def test_wen_yu_stokes_and_newton_limits():
    mu, rho, d, eps = 1.0, 1.0, 0.01, 0.9
    slip = 1e-6  # Re = 9e-9: C_D (1 + ...) -> 24/Re, beta -> 18 mu (1-eps) eps^-2.65 / d^2
    assert wen_yu(eps, slip, d, rho, mu) == pytest.approx(18 * mu * (1 - eps) * eps**-2.65 / d**2, rel=1e-6)
    slip = 1e6  # Re >> 1000: C_D = 0.44
    assert wen_yu(eps, slip, d, rho, mu) == pytest.approx(0.75 * 0.44 * eps * (1 - eps) * rho * slip * eps**-2.65 / d)
    assert gidaspow(eps, slip, d, rho, mu) == wen_yu(eps, slip, d, rho, mu)


def test_particle_coefficient_gives_ergun_pressure_gradient():
    # a bed of spheres at eps: the drag per unit bed volume, n K (u - v) with n = (1-eps)/V,
    # equals beta (u - v) -- Ergun's pressure gradient for superficial velocity eps u.
    r, eps, u = 0.02, 0.4, 2.0
    k = particle_drag_coefficient("gidaspow", eps, u, r, 0.716, 1.88e-5)
    n = (1 - eps) / (4 / 3 * np.pi * r**3)
    us = eps * u
    d = 2 * r
    dp_dx = 150 * (1 - eps) ** 2 * 1.88e-5 * us / (eps**3 * d**2) + 1.75 * (1 - eps) * 0.716 * us**2 / (eps**3 * d)
    assert n * k * u == pytest.approx(dp_dx * eps, rel=1e-12)  # the gas feels eps grad p
    assert set(DRAG_LAWS) >= {"gidaspow"}


@pytest.mark.parametrize("law", DRAG_LAWS)
def test_every_drag_law_is_positive_and_finite(law):
    eps, slip = np.meshgrid(np.linspace(0.3, 0.999, 50), np.logspace(-6, 3, 50))
    beta = DRAG_LAWS[law](eps, slip, 0.0035, 1.23, 1.78e-5)
    assert np.all(np.isfinite(beta)) and np.all(beta > 0)


@pytest.mark.parametrize("law", DRAG_LAWS)
def test_every_drag_law_is_dimensionally_consistent(law):
    # beta d^2 / mu is a function of eps and Re = rho d |u - v| / mu alone: doubling d and tripling mu
    # with rho x 3/2 (the same Re) leaves it unchanged; and in creeping flow beta is viscous, ~ mu and
    # free of rho (at Re < 3e-8 the inertial terms are below 0.15 Re^0.687 = 1e-6 of it; Wen-Yu floors
    # Re at 1e-12)
    eps, slip = np.meshgrid(np.linspace(0.35, 0.99, 40), np.logspace(-4, 2, 40))
    d, rho, mu = 0.004, 1.2, 1.8e-5
    group = DRAG_LAWS[law](eps, slip, d, rho, mu) * d**2 / mu
    scaled = DRAG_LAWS[law](eps, slip, 2 * d, 1.5 * rho, 3 * mu) * (2 * d) ** 2 / (3 * mu)
    assert np.allclose(scaled, group, rtol=1e-12, atol=0)
    eps, slip = eps[0], 1e-11  # Re 9e-11 to 3e-8
    creeping = DRAG_LAWS[law](eps, slip, d, rho, mu)
    assert DRAG_LAWS[law](eps, slip, d, 10 * rho, mu) == pytest.approx(creeping, rel=3e-6)
    assert DRAG_LAWS[law](eps, slip, d, rho, 10 * mu) == pytest.approx(10 * creeping, rel=3e-6)


def test_the_blended_gidaspow_has_no_jump_and_keeps_its_limits():
    from tuyere.coupling.drag import huilin_gidaspow

    args = (10.0, 0.0035, 1.23, 1.78e-5)  # Re ~ 1900 (C_D = 0.44): Wen-Yu is 3.7 times below Ergun at 0.8
    below, above = 0.8 - 1e-9, 0.8 + 1e-9
    assert gidaspow(below, *args) / gidaspow(above, *args) == pytest.approx(3.7, rel=0.01)
    assert huilin_gidaspow(below, *args) == pytest.approx(huilin_gidaspow(above, *args), rel=1e-6)
    assert huilin_gidaspow(0.8, *args) == pytest.approx(0.5 * (ergun(0.8, *args) + wen_yu(0.8, *args)), rel=1e-12)
    # 1 - phi ~ 1 / (pi 262.5 |eps - 0.8|) decays only algebraically: 0.003 at eps = 0.4 and 0.008 at 0.95,
    # where Ergun is ~5 times Wen-Yu: the blend stays ~4 % above Wen-Yu
    assert huilin_gidaspow(0.4, *args) == pytest.approx(ergun(0.4, *args), rel=2e-3)
    assert huilin_gidaspow(0.95, *args) == pytest.approx(wen_yu(0.95, *args), rel=0.04)
