"""Invariants: energy of an elastic frictionless box, momentum of an
isolated collision, momentum exchange with the gas, periodic z."""


import numpy as np
import pytest

from tuyere.particles import DEMSystem, Wall, kinetic_energy

R, RHO, G, NU = 0.01, 1000.0, 1.0e7, 0.21


def _free(dt, *, e=0.5, mu=0.5, mur=0.3, lo=(-0.5, -0.5, -0.5), hi=(0.5, 0.5, 0.5), walls=(), gravity=(0, 0, 0)):
    return DEMSystem.create(dt, lo=lo, hi=hi, radius_max=R, shear_modulus=G, poisson_ratio=NU, restitution=e,
                            friction=mu, rolling_friction=mur, walls=walls, gravity=gravity)


def test_elastic_frictionless_box_conserves_energy():
    rng = np.random.default_rng(3)
    L, lz = 0.2, 0.1
    walls = [Wall.plane("x0", (0, 0, 0), (1, 0, 0), friction=0.0), Wall.plane("x1", (L, 0, 0), (-1, 0, 0), friction=0.0),
             Wall.plane("y0", (0, 0, 0), (0, 1, 0), friction=0.0), Wall.plane("y1", (0, L, 0), (0, -1, 0), friction=0.0)]
    s = _free(5e-6, e=1.0, mu=0.0, mur=0.0, lo=(0, 0, 0), hi=(L, L, lz), walls=walls)
    g = np.arange(0.012, L - 0.011, 0.022)
    gz = np.arange(0.011, lz, 0.025)
    pos = np.stack(np.meshgrid(g, g, gz, indexing="ij"), -1).reshape(-1, 3)
    radius = rng.uniform(0.008, R, len(pos))
    st = s.new_state(pos, radius, RHO, velocity=rng.normal(0, 1.0, pos.shape),
                     angular_velocity=rng.normal(0, 50.0, pos.shape))
    energy = lambda: kinetic_energy(st) + s.elastic_energy(st)
    e0 = energy()
    drift = []
    for _ in range(100):
        s.step(st, 100)
        drift.append(energy() / e0 - 1)
    assert st.step == 10_000
    assert np.abs(drift).max() < 1e-3
    assert st.builds > 10 and len(st.position) == 324


def _momenta(st):
    p = (st.mass[:, None] * st.velocity).sum(0)
    l = (np.cross(st.position, st.mass[:, None] * st.velocity) + st.inertia[:, None] * st.angular_velocity).sum(0)
    p_scale = (st.mass * np.linalg.norm(st.velocity, axis=1)).sum()
    l_scale = (st.mass * np.linalg.norm(st.position, axis=1) * np.linalg.norm(st.velocity, axis=1)).sum() + (
        st.inertia * np.linalg.norm(st.angular_velocity, axis=1)).sum()
    return p, l, p_scale, l_scale


@pytest.mark.parametrize("radii, mur", [((R, R), 0.3), ((R, 0.6 * R), 0.0)])
def test_isolated_collision_conserves_momentum_to_round_off(radii, mur):
    # oblique, spinning, frictional, damped. (EDEM type-A rolling resistance puts the lever arm R_i on each
    # sphere, so its torque pair sums to zero only for equal radii: rolling off for the unequal pair.)
    s = _free(1e-6, e=0.5, mu=0.4, mur=mur)
    ra, rb = radii
    st = s.new_state([[-ra - 1e-5, 0.3 * rb, 0.02], [rb + 1e-5, -0.2 * ra, 0.021]], radii, RHO,
                     velocity=[[1.0, 0.1, -0.2], [-0.5, 0.3, 0.1]], angular_velocity=[[10, -30, 50], [-20, 5, 8]])
    p0, l0, ps, ls = _momenta(st)
    touched = False
    for _ in range(40):
        s.step(st, 100)
        touched |= bool(s.contacts_per_particle(st).any())
    p1, l1, _, _ = _momenta(st)
    assert touched and s.contacts_per_particle(st).sum() == 0
    assert np.abs(p1 - p0).max() < 1e-14 * ps
    assert np.abs(l1 - l0).max() < 1e-13 * ls


def test_external_force_is_the_particle_momentum_change():
    # two spheres colliding under external forces: the contacts cancel, so the particles' momentum
    # changes by the forces' impulse n dt sum f, to round-off: at most one rounding of each
    # velocity per half kick, 2 n eps sum m |v|
    s = _free(1e-6)
    st = s.new_state([[-R - 1e-5, 0, 0], [R + 1e-5, 0.001, 0]], R, RHO, velocity=[[1, 0, 0], [-1, 0, 0]])
    f = np.array([[0.0, 0.01, 0.0], [0.002, 0.0, -0.003]])
    p0, _, ps, _ = _momenta(st)
    n = 3000
    for _ in range(3):
        s.step(st, n // 3, force=f[st.ids])  # in the state's current order
    p1, _, _, _ = _momenta(st)
    assert s.contacts_per_particle(st).sum() == 0 and st.builds > 1  # they met and parted
    assert np.abs((p1 - p0) - n * s.dt * f.sum(0)).max() < 2 * n * np.finfo(float).eps * ps


def test_a_free_sphere_under_a_constant_force_falls_as_a_parabola():
    # velocity Verlet is exact for a constant force: x = x0 + v0 t + f t^2 / 2m, v = v0 + f t / m
    s = _free(1e-3)
    st = s.new_state([[0, 0, 0]], R, RHO, velocity=[[0.1, 0, 0]])
    m = st.mass[0]
    f = np.array([[0.02, -0.05, 0.01]]) * m
    s.step(st, 200, force=f)
    t = 200 * s.dt
    assert st.velocity[0] == pytest.approx([0.1 + 0.02 * t, -0.05 * t, 0.01 * t], rel=1e-12)
    assert st.position[0] == pytest.approx([0.1 * t + 0.01 * t * t, -0.025 * t * t, 0.005 * t * t], rel=1e-12)


def _z_pair(z0, lz):
    walls = [Wall.plane("floor", (0, 0, 0), (0, 1, 0), friction=0.5)]
    s = _free(2e-6, lo=(-0.1, 0, 0), hi=(0.1, 0.2, lz), walls=walls, gravity=(0, -9.81, 0))
    st = s.new_state([[0, R - 1e-6, z0], [0, R - 1e-6, z0 + 2 * R - 2e-6]], R, RHO,
                     velocity=[[0.05, 0, 0.4], [0, 0, 0.4]], angular_velocity=[[0, 0, 0], [0, 0, 30.0]])
    m = st.mass[0]
    # pressed together along z by equal and opposite external forces
    push = np.array([[0, 0, 0.2 * m * 9.81], [0, 0, -0.2 * m * 9.81]])
    return s, st, push


def test_contact_across_the_periodic_boundary_is_kept():
    lz = 0.1
    runs = []
    for z0 in (lz - 2.5 * R, 0.5 * lz - 2.5 * R):  # crossing z = lz, and the same pair in the middle
        s, st, push = _z_pair(z0, lz)
        rel, spring = [], []
        for _ in range(50):
            s.step(st, 250, force=push[st.ids])
            a, b = np.flatnonzero(st.ids == 0)[0], np.flatnonzero(st.ids == 1)[0]
            d = st.position[b] - st.position[a]
            d[2] -= lz * np.round(d[2] / lz)
            rel.append(np.r_[d, st.velocity[b] - st.velocity[a]])
            spring.append(np.linalg.norm(st.shear[: st.n_pairs], axis=1).max())
            assert np.linalg.norm(d) < 2 * R  # in contact all along
        runs.append((np.array(rel), np.array(spring), st))
    (rel_x, spring_x, st_x), (rel_m, spring_m, _) = runs
    assert st_x.position[:, 2].min() < 0.3 * lz  # the pair did cross
    assert (spring_x > 0).all()
    assert np.abs(rel_x - rel_m).max() < 1e-9
    assert np.abs(spring_x - spring_m).max() < 1e-12
