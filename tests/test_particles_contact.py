"""Normal impacts against independent answers: Hertz's contact time, and a
tight solve_ivp integration of the same force law (which also gives the
achieved restitution of this damping form)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import beta as beta_fn

from tuyere.particles import DEMSystem, Wall
from tuyere.particles.contact import damping_factor, hertz_mindlin

R, RHO, G, NU = 0.01, 1000.0, 1.0e7, 0.21
MASS = 4 / 3 * math.pi * R**3 * RHO


def _system(dt, e, walls=()):
    return DEMSystem.create(dt, lo=(-0.5, -0.5, -0.5), hi=(0.5, 0.5, 0.5), radius_max=R, shear_modulus=G,
                            poisson_ratio=NU, restitution=e, friction=0.5, walls=walls, gravity=(0, 0, 0))


def _pair(system, v):
    """Two spheres approaching along x at +-v/2, just apart."""
    return system.new_state([[-R - 1e-6, 0, 0], [R + 1e-6, 0, 0]], R, RHO, velocity=[[v / 2, 0, 0], [-v / 2, 0, 0]])


def _wall_state(system, v):
    return system.new_state([[0, R + 1e-6, 0]], R, RHO, velocity=[[0, -v, 0]])


def _floor():
    return [Wall.plane("floor", (0, 0, 0), (0, 1, 0), friction=0.5)]


def _collide(system, state, overlap, rel_velocity, n_max):
    """Step one at a time; returns (contact duration s, rebound speed m/s)."""
    t_in = t_out = None
    prev = overlap(state)
    for _ in range(n_max):
        system.step(state, 1)
        d = overlap(state)
        if prev <= 0 < d and t_in is None:
            t_in = state.time - system.dt * d / (d - prev)
        if prev > 0 >= d:
            t_out = state.time - system.dt * (-d) / (prev - d)
            break
        prev = d
    assert t_out is not None, "no separation"
    return t_out - t_in, rel_velocity(state)


def _pair_overlap(s):
    return 2 * R - abs(s.position[0, 0] - s.position[1, 0]) if s.ids[0] == 0 else 2 * R - abs(s.position[1, 0] - s.position[0, 0])


def _pair_rebound(s):
    v = s.velocity[np.argsort(s.ids)]
    return v[1, 0] - v[0, 0]


def _wall_overlap(s):
    return R - s.position[0, 1]


def _wall_rebound(s):
    return s.velocity[0, 1]


def _hertz_time(mstar, rstar, estar, v):
    """Hertz: t_c = 2 (dmax / v) int_0^1 (1 - x^(5/2))^(-1/2) dx,
    dmax = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5)."""
    dmax = (15 * mstar * v**2 / (16 * estar * math.sqrt(rstar))) ** 0.4
    return 2 * dmax / v * 0.4 * beta_fn(0.4, 0.5)


def _ivp(mstar, rstar, estar, e, v):
    """Rebound speed of m* d'' = -(4/3 E* sqrt(R*) d^1.5 + c sqrt(Sn m*) d'), d(0) = 0, d'(0) = v."""
    c = damping_factor(e) if e < 1 else 0.0

    def rhs(t, y):
        d = max(y[0], 0.0)
        sn = 2 * estar * math.sqrt(rstar * d)
        return [y[1], -(4 / 3 * estar * math.sqrt(rstar) * d**1.5 + c * math.sqrt(sn * mstar) * y[1]) / mstar]

    end = lambda t, y: y[0]
    end.terminal, end.direction = True, -1
    sol = solve_ivp(rhs, [0, 1], [0.0, v], events=end, rtol=1e-12, atol=1e-16, method="DOP853")
    return -sol.y_events[0][0][1], sol.t_events[0][0]


def test_restitution_of_this_damping_form_is_e():
    # the force law itself (solve_ivp, independent of the DEM) returns e to 1e-9
    s = _system(1e-7, 0.5)
    for e in (0.1, 0.5, 0.9):
        for v in (0.1, 1.0, 5.0):
            out, _ = _ivp(MASS / 2, R / 2, s.modulus, e, v)
            assert out / v == pytest.approx(e, rel=1e-9)


@pytest.mark.parametrize("kind", ["pair", "wall"])
def test_elastic_contact_time_matches_hertz(kind):
    v = 1.0
    if kind == "pair":
        s = _system(1.0, 1.0)
        mstar, rstar, estar = MASS / 2, R / 2, s.modulus
    else:
        s = _system(1.0, 1.0, _floor())
        mstar, rstar, estar = MASS, R, s.wall_modulus
    tc = _hertz_time(mstar, rstar, estar, v)
    s = _system(tc / 2000, 1.0, s.walls)
    state = _pair(s, v) if kind == "pair" else _wall_state(s, v)
    fns = (_pair_overlap, _pair_rebound) if kind == "pair" else (_wall_overlap, _wall_rebound)
    duration, rebound = _collide(s, state, *fns, 5000)
    assert duration == pytest.approx(tc, rel=0.02)
    assert duration == pytest.approx(tc, rel=2e-3)  # in fact much closer
    assert rebound == pytest.approx(v, rel=1e-4)


@pytest.mark.parametrize("kind", ["pair", "wall"])
@pytest.mark.parametrize("e", [0.1, 0.5, 0.9])
def test_rebound_matches_solve_ivp(kind, e):
    for v in (0.1, 1.0, 5.0):
        s = _system(1.0, e, _floor() if kind == "wall" else ())
        mstar, rstar, estar = (MASS / 2, R / 2, s.modulus) if kind == "pair" else (MASS, R, s.wall_modulus)
        ref, tc = _ivp(mstar, rstar, estar, e, v)
        s = _system(tc / 500, e, s.walls)
        state = _pair(s, v) if kind == "pair" else _wall_state(s, v)
        fns = (_pair_overlap, _pair_rebound) if kind == "pair" else (_wall_overlap, _wall_rebound)
        _, rebound = _collide(s, state, *fns, 3000)
        assert rebound == pytest.approx(ref, rel=0.01)
        assert rebound / v == pytest.approx(e, rel=0.01)  # achieved restitution


def test_coulomb_cap_truncates_spring():
    # a long spring on a weakly loaded contact slides: |Ft| = mu |Fn| and the spring holds St |s| = mu |Fn|
    fn, ft, spring = hertz_mindlin(1e-5, 0.0, [0, 0, 0], [1e-3, 0, 0], [0, 1, 0], reduced_radius=R,
                                   reduced_mass=MASS, modulus=1e7, shear_modulus=4e6, restitution=0.5,
                                   friction=0.3, dt=1e-6)
    assert fn == pytest.approx(4 / 3 * 1e7 * math.sqrt(R) * 1e-5**1.5)
    assert np.linalg.norm(ft) == pytest.approx(0.3 * fn)
    st = 8 * 4e6 * math.sqrt(R * 1e-5)
    assert st * np.linalg.norm(spring) == pytest.approx(0.3 * fn)
    assert ft[0] < 0 and ft[1] == ft[2] == 0


def test_spring_is_rotated_into_the_contact_plane():
    # a spring with a normal component is projected and rescaled to its length
    _, _, spring = hertz_mindlin(1e-4, 0.0, [0, 0, 0], [1e-6, 1e-6, 0], [0, 1, 0], reduced_radius=R,
                                 reduced_mass=MASS, modulus=1e7, shear_modulus=4e6, restitution=0.5,
                                 friction=10.0, dt=1e-6)
    assert spring[1] == 0.0
    assert np.linalg.norm(spring) == pytest.approx(math.sqrt(2) * 1e-6)


@pytest.mark.parametrize("tilt", [1e-3, 1e-6, 1e-10])
def test_a_slightly_tilted_spring_keeps_its_length_to_round_off(tilt):
    # the normal turns little in a step: x = (s.n)^2/|s|^2 ~ 1e-6, 1e-12 and 1e-20 here, the kernel's
    # three branches (the root of the ratio of lengths, 1 + x/2, nothing below x = 1e-16)
    s0 = 1e-6 * np.array([math.cos(tilt), math.sin(tilt), 0.3])
    s0 /= np.linalg.norm(s0) / 1e-6
    n = np.array([0.0, 1.0, 0.0])
    _, _, spring = hertz_mindlin(1e-4, 0.0, [0, 0, 0], s0, n, reduced_radius=R, reduced_mass=MASS, modulus=1e7,
                                 shear_modulus=4e6, restitution=0.5, friction=10.0, dt=1e-6)
    assert abs(spring @ n) < 1e-30
    assert np.linalg.norm(spring) == pytest.approx(1e-6, rel=4e-16)
