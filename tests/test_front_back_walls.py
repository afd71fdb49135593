"""Front and back walls (``walls.front_back``) in place of the periodic z of the slot."""

import numpy as np
import pytest

from tuyere.case import load_case
from tuyere.errors import CaseError
from tuyere.gas import GasGrid, GasSolver
from tuyere.particles import DEMSystem, bed_statistics, pack, settle

WALLS = ["walls.front_back=true"]


def test_front_and_back_are_named_walls_only_when_present():
    with pytest.raises(CaseError, match="walls: stress_free"):
        load_case("tiny", ["walls.stress_free=['front']"])
    case = load_case("tiny", WALLS + ["walls.stress_free=['back']"])
    names = {w.name: w for w in DEMSystem.from_case(case, 1e-5).walls}
    assert {"front", "back"} <= set(names)
    assert names["back"].friction == 0.0 and names["front"].friction == case.contact.friction_wall
    assert not {"front", "back"} & {w.name for w in DEMSystem.from_case(load_case("tiny"), 1e-5).walls}


def test_a_sphere_bounces_off_the_front_wall_and_wraps_without_it():
    for front_back, expect in ((True, "bounce"), (False, "wrap")):
        case = load_case("tiny", ["walls.front_back=%s" % str(front_back).lower()])
        system = DEMSystem.from_case(case, 2e-5)
        state = system.new_state(np.array([[0.3, 0.5, 0.015]]), np.array([0.01]), 1000.0)
        state.velocity[0] = (0.0, 0.0, -0.5)
        system.step(state, 2500)  # 0.05 s: 25 mm of travel towards z = 0, without gravity's effect on z
        z, vz = state.position[0, 2], state.velocity[0, 2]
        if expect == "bounce":
            assert 0.01 * 0.95 < z < case.domain.thickness and vz > 0
            assert vz == pytest.approx(0.5 * case.contact.restitution, rel=0.35)  # e = 0.1, plus the tangential part
        else:
            assert vz == pytest.approx(-0.5) and z == pytest.approx(0.015 - 0.025 + case.domain.thickness, abs=1e-6)


def test_the_charge_and_the_settled_bed_stay_between_the_walls():
    case = load_case("tiny", WALLS + ["particles.count=600"])
    charge = pack(case)
    r, z = charge.radius, charge.position[:, 2]
    assert np.all(z - r > 0) and np.all(z + r < case.domain.thickness)
    bed, info = settle(case, charge)
    assert info["settled"]
    r, z = bed.radius, bed.position[:, 2]
    # overlaps with the walls stay a small fraction of a radius (Hertz under the bed's weight)
    assert np.all(z - r > -0.02 * r) and np.all(z + r < case.domain.thickness + 0.02 * r)
    # 600 spheres of 20 mm in the 0.6 x 0.0443 m slot: 0.095 m of solid, ~0.17 m of bed
    assert 0.12 < bed_statistics(bed, case)["bed_height_m"] < 0.25


def test_the_walls_carry_the_weight_of_a_bed_at_rest():
    """Statics: at rest the walls' loads add up to the bed's weight; a resting sphere loads the floor with m g."""
    case = load_case("tiny", WALLS + ["particles.count=600"])
    system = DEMSystem.from_case(case, case.dem.settle_step)
    one = system.new_state(np.array([[0.3, 0.00999, 0.02]]), np.array([0.01]), 1000.0)
    system.step(one, 20000)  # 0.4 s: the bounce (e = 0.1) dies out
    loads = system.wall_forces(one)
    assert loads["floor"][1] == pytest.approx(-one.mass[0] * 9.81, rel=1e-3)
    assert all(np.allclose(f, 0) for name, f in loads.items() if name != "floor")
    bed, info = settle(case, pack(case))
    assert info["settled"]
    system = DEMSystem.from_case(case, case.dem.settle_step)
    weight = bed.mass.sum() * 9.81
    # the residual motion (1e-6 J a sphere) makes one snapshot's balance scatter by ~1.2 %; over 1000 steps
    # (0.05 s, ~15 periods of a contact) the mean is within 0.3 % of the weight plus the bias of the damping
    # taken with the full-step velocities (0.5 % here): 2 % is over 3 sigma
    samples = []
    for _ in range(1000):
        samples.append(system.wall_forces(bed))
        system.step(bed, 1)
    loads = {name: np.mean([s[name] for s in samples], axis=0) for name in samples[0]}
    assert sum(f[1] for f in loads.values()) == pytest.approx(-weight, rel=0.02)
    # the friction walls take a share of it (Janssen): 17 cm of bed in a 4.4 cm slot, mu_w = 0.56
    assert loads["front"][1] + loads["back"][1] < -0.05 * weight


def test_gas_between_front_and_back_walls_conserves_mass_with_no_flow_through_them():
    case = load_case("tiny", WALLS)
    grid = GasGrid.from_case(case)
    assert grid.periodic(0) is False and grid.periodic(2) is False
    solver = GasSolver(grid, case)
    yc = grid.centres()[1]
    e = np.broadcast_to(np.where(yc < 0.45, 0.4, 1.0)[None, :, None], grid.shape).copy()
    state = solver.initial_state(e)
    d, mu, rho = case.particles.diameter, case.gas.viscosity, case.gas.density
    for _ in range(40):
        speed = np.linalg.norm(state.cell_velocity(), axis=-1)
        beta = np.where(e < 0.8, 150 * (1 - e) ** 2 * mu / (e * d * d) + 1.75 * (1 - e) * rho * speed / d, 0.0)
        state = solver.step(state, solver.time_step(state), sink_coefficient=beta)
    w = state.u[2]
    assert w.shape[2] == grid.shape[2] + 1 and np.all(w[:, :, 0] == 0) and np.all(w[:, :, -1] == 0)
    m = solver.mass_flow(state)
    assert m["inlet_kg_s"] > 0 and abs(m["outlet_kg_s"] - m["inlet_kg_s"]) < 1e-3 * m["inlet_kg_s"]


@pytest.mark.parametrize("walls, gas, periodic", [
    ("true", None, False), ("false", None, True), ("true", "periodic", True), ("false", "walls", False)])
def test_the_gas_z_boundaries_follow_the_walls_unless_set(walls, gas, periodic):
    over = [f"walls.front_back={walls}"] + ([] if gas is None else [f"gas.front_back='{gas}'"])
    case = load_case("tiny", over)
    assert GasGrid.from_case(case).periodic(2) is periodic
    assert ("front" in {w.name for w in DEMSystem.from_case(case, 1e-5).walls}) is (walls == "true")
