"""Friction and rolling resistance against rigid-body mechanics."""

import math

import numpy as np
import pytest

from tuyere.particles import DEMSystem, Wall

R, RHO, G, NU, GRAV = 0.01, 1000.0, 1.0e7, 0.21, 9.81
MASS = 4 / 3 * math.pi * R**3 * RHO


def _system(dt, walls, *, friction=0.5, rolling=0.0, skin=None, gravity=(0, -GRAV, 0), spin="relative"):
    return DEMSystem.create(dt, lo=(-0.2, -0.2, -0.2), hi=(0.2, 0.2, 0.2), radius_max=R, shear_modulus=G,
                            poisson_ratio=NU, restitution=0.5, friction=friction, rolling_friction=rolling,
                            walls=walls, skin=skin, gravity=gravity, rolling_spin=spin)


def _rest_overlap(estar, rstar, load):
    return (load / (4 / 3 * estar * math.sqrt(rstar))) ** (2 / 3)


def _on_floor(mu, mur, dt):
    s = _system(dt, [Wall.plane("floor", (0, 0, 0), (0, 1, 0), friction=mu, rolling_friction=mur)])
    d = _rest_overlap(s.wall_modulus, R, MASS * GRAV)
    return s, d


def _record(system, state, n_chunks, chunk, fn):
    out = []
    for _ in range(n_chunks):
        system.step(state, chunk)
        out.append((state.time, *fn(state)))
    return np.array(out)


def test_sliding_sphere_decelerates_at_mu_g_and_rolls_at_five_sevenths():
    mu, v0 = 0.3, 1.0
    s, d = _on_floor(mu, 0.0, 1e-5)
    st = s.new_state([[0, R - d, 0]], R, RHO, velocity=[[v0, 0, 0]])
    rec = _record(s, st, 150, 100, lambda x: (x.velocity[0, 0], -x.angular_velocity[0, 2] * R))
    t, v, wr = rec.T
    t_roll = 2 * v0 / (7 * mu * GRAV)
    slide = (t > 0.01) & (t < t_roll - 0.01)
    slope = np.polyfit(t[slide], v[slide], 1)[0]
    assert slope == pytest.approx(-mu * GRAV, rel=2e-3)
    rolling = t > t_roll + 0.01
    assert v[rolling] == pytest.approx(5 / 7 * v0, rel=2e-3)
    assert wr[rolling] == pytest.approx(v[rolling], rel=1e-3)  # pure rolling


def test_rolling_resistance_decelerates_at_five_sevenths_mur_g_and_stops():
    mur, v0 = 0.2, 0.5
    s, d = _on_floor(0.5, mur, 1e-5)
    st = s.new_state([[0, R - d, 0]], R, RHO, velocity=[[v0, 0, 0]], angular_velocity=[[0, 0, -v0 / R]])
    rec = _record(s, st, 250, 200, lambda x: (x.velocity[0, 0], x.angular_velocity[0, 2], x.position[0, 0]))
    t, v, w, x = rec.T
    a = 5 / 7 * mur * GRAV
    t_stop = v0 / a
    rolling = (t > 0.02) & (t < t_stop - 0.02)
    assert np.polyfit(t[rolling], v[rolling], 1)[0] == pytest.approx(-a, rel=5e-3)
    rest = t > t_stop + 0.02
    assert rest.sum() > 20
    # the tangential spring loaded during the deceleration rings down (|v| ~ 1e-5 v0), then rest
    assert np.all(np.abs(v[rest]) < 1e-5 * v0) and abs(v[-1]) < 1e-12 and abs(w[-1]) < 1e-10
    assert np.all(w <= 1e-12)  # the spin never reverses
    assert x[-1] == pytest.approx(v0**2 / (2 * a), rel=5e-3)  # stopping distance


def _tilted(theta, mu, mur, dt, skin):
    n = np.array([-math.sin(theta), math.cos(theta), 0.0])
    s = _system(dt, [Wall.plane("slope", (0, 0, 0), n, friction=mu, rolling_friction=mur)], skin=skin)
    d = _rest_overlap(s.wall_modulus, R, MASS * GRAV * math.cos(theta))
    return s, s.new_state([n * (R - d)], R, RHO), n


def test_sphere_stays_on_a_slope_below_the_friction_angle():
    # tan 10 deg = 0.18 < mu_r = 0.3 < mu = 0.5; a skin of 1e-12 m rebuilds the list at every twitch
    s, st, n = _tilted(math.radians(10), 0.5, 0.3, 1e-5, 1e-12)
    s.step(st, 10_000)  # the tangential spring takes up the load
    x1, b1 = st.position.copy(), st.builds
    for _ in range(90):  # at rest nothing moves past the skin: force a list rebuild every 1000 steps
        s.step(st, 1000)
        s.prepare(st)
    assert st.builds - b1 >= 90  # the wall spring is carried over every rebuild while it rests
    assert np.linalg.norm(st.position - x1) < 1e-9
    assert np.abs(st.velocity).max() < 1e-10


def test_sphere_slides_down_a_slope_above_the_friction_angle():
    theta, mu = math.radians(30), 0.1  # tan 30 deg > 3.5 mu: slides while rolling
    s, st, n = _tilted(theta, mu, 0.0, 1e-5, None)
    down = np.array([-math.cos(theta), -math.sin(theta), 0.0])
    rec = _record(s, st, 50, 200, lambda x: (x.velocity[0] @ down,))
    t, v = rec.T
    a = GRAV * (math.sin(theta) - mu * math.cos(theta))
    assert np.polyfit(t[t > 0.01], v[t > 0.01], 1)[0] == pytest.approx(a, rel=2e-3)


def test_pair_history_survives_list_rebuilds():
    # sphere A rests on a heavy sphere B (held by a force that cancels its weight); the line of centres is
    # 10 deg off vertical: only the pair's tangential spring and rolling resistance hold A up. With a skin
    # of 1e-12 m the list (and the particle order) is rebuilt thousands of times; losing the spring would
    # let A slide off.
    theta = math.radians(10)
    s = _system(1e-5, [], friction=0.5, rolling=0.3, skin=1e-12)
    n = np.array([-math.sin(theta), math.cos(theta), 0.0])
    heavy = 1e9
    mstar = MASS * MASS * heavy / (MASS + MASS * heavy)
    d = _rest_overlap(s.modulus, R / 2, MASS * GRAV * math.cos(theta))
    st = s.new_state([[0, 0, 0], n * (2 * R - d)], R, [RHO * heavy, RHO])
    # B's support exerts no torque, so A's weight turns the pair about B's centre (at 4e-7 rad/s^2 with
    # I_B = 0.4 m_B R^2, 4 nm in 1 s); a larger I_B makes B a fixed support
    st.inertia[0] *= 1e6
    assert mstar == pytest.approx(MASS)

    def lift(state):
        f = np.zeros((2, 3))
        f[state.ids == 0, 1] = state.mass[state.ids == 0] * GRAV
        return f

    for _ in range(10):
        s.step(st, 1000, force=lift(st))
    rel = lambda x: x.position[x.ids == 1][0] - x.position[x.ids == 0][0]
    r1, b1 = rel(st), st.builds
    for _ in range(90):
        s.step(st, 1000, force=lift(st))
    assert st.builds - b1 > 1000
    assert np.linalg.norm(rel(st) - r1) < 1e-9


def _spinning_stack(spin, sense):
    """Sphere A resting on sphere B (B held up by a force equal to both weights), the line of centres
    vertical; both spin about it at 20 rad/s, B in the same sense (sense 1) or the opposite (-1).
    Returns the spins about y, (t, w_A, w_B)."""
    s = _system(1e-5, [], friction=0.5, rolling=0.3, spin=spin)
    d = _rest_overlap(s.modulus, R / 2, MASS * GRAV)
    w0 = 20.0
    st = s.new_state([[0, 0, 0], [0, 2 * R - d, 0]], R, RHO, angular_velocity=[[0, sense * w0, 0], [0, w0, 0]])
    lift = np.zeros((2, 3))
    lift[:, 1] = np.where(st.ids == 0, 2 * MASS * GRAV, 0.0)
    out = []
    for _ in range(80):  # 0.04 s; own spin stops them at 0.027 s
        s.step(st, 50, force=lift)
        w = st.angular_velocity[np.argsort(st.ids), 1]
        out.append((st.time, w[1], w[0]))
    return np.array(out).T


@pytest.mark.parametrize("sense", [1, -1])
def test_own_spin_rolling_resistance_stops_each_sphere_and_relative_only_their_difference(sense):
    # the contact point does not slip (spin along the normal), so only the rolling torque acts:
    # own spin (EDEM's standard model): each sphere decelerates at mu_r |Fn| R / I = 2.5 mu_r g / R and stops;
    # relative spin: a pair spinning together (w_A = w_B) feels nothing, counter-spinning ones (w_B = -w_A)
    # the same torques as under own spin
    a = 2.5 * 0.3 * GRAV / R
    t, wa, wb = _spinning_stack("own", sense)
    t_stop = 20.0 / a
    run = (t > 0.002) & (t < t_stop - 0.002)
    assert np.polyfit(t[run], wa[run], 1)[0] == pytest.approx(-a, rel=1e-2)
    assert np.polyfit(t[run], sense * wb[run], 1)[0] == pytest.approx(-a, rel=1e-2)
    rest = t > t_stop + 0.002
    assert rest.sum() > 5 and np.all(np.abs(wa[rest]) < 1e-9) and np.all(np.abs(wb[rest]) < 1e-9)
    t, wa_rel, wb_rel = _spinning_stack("relative", sense)
    if sense == 1:
        assert np.all(wa_rel == 20.0) and np.all(wb_rel == 20.0)
    else:
        assert wa_rel == pytest.approx(wa, abs=1e-9) and wb_rel == pytest.approx(wb, abs=1e-9)
