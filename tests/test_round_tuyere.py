"""The round tuyere for the particles (`tuyere.particles.mesh.round_tuyere`): a closed cylinder of the pipe's
outer radius, a sphere resting on it carries its weight once, and the `cold-model-round` preset checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from conftest import check_error
from tuyere.case import load_case
from tuyere.cli import main
from tuyere.particles import DEMSystem
from tuyere.particles.mesh import TUYERE_SAGITTA, case_meshes


def _pipe(case):
    meshes = case_meshes(case, "blast")
    assert [m.name for m in meshes] == ["tuyere"]
    return meshes[0]


def test_the_round_tuyere_is_a_closed_cylinder_of_the_pipes_outer_radius():
    """Watertight with outward normals and the volume of a polygonal prism; its faces touch the circle of
    R_o = D/2 + t (circumscribed: no particle centre closer to the axis than R_o + R) and its corners stand
    out by at most TUYERE_SAGITTA of the smallest radius."""
    case = load_case("cold-model-round")
    t, d = case.tuyere, case.domain
    pipe = _pipe(case)
    mesh = trimesh.Trimesh(pipe.vertices, pipe.triangles, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0 and pipe.closed
    r_out = 0.5 * t.diameter + t.wall_thickness
    assert r_out == pytest.approx(0.006)
    axis = np.array([0.0, t.axis_height, 0.5 * d.thickness])
    side = np.abs(pipe.normals[:, 0]) < 0.5
    centre = pipe.vertices[pipe.triangles].mean(axis=1)
    # a side face's plane lies at distance R_o from the axis: n . (x - axis) = R_o
    reach = np.einsum("ij,ij->i", pipe.normals[side], pipe.vertices[pipe.triangles[side, 0]] - axis)
    np.testing.assert_allclose(reach, r_out, rtol=1e-12)
    assert np.all(np.einsum("ij,ij->i", pipe.normals[side], (centre - axis)[side]) > 0)  # outward
    corner = np.hypot(*(pipe.vertices[:, 1:] - axis[1:]).T)
    assert corner.max() - r_out <= TUYERE_SAGITTA * case.particles.radius_min
    assert pipe.vertices[:, 0].min() == 0.0 and pipe.vertices[:, 0].max() == pytest.approx(t.protrusion)
    n = side.sum() // 2
    assert mesh.volume == pytest.approx(n * r_out**2 * math.tan(math.pi / n) * t.protrusion, rel=1e-12)


def test_a_sphere_resting_on_the_round_tuyere_carries_its_weight_once():
    """A 3.5 mm bead dropped on the top of the pipe comes to rest on its top face: the tuyere's load is m g
    (to 1e-3, the damped rebounds gone after 50 ms at e = 0.5) and its centre stands at
    y = axis + R_o + R - delta with delta a single Hertz contact's (m g = 4/3 E* sqrt(R) delta^1.5)."""
    case = load_case("cold-model-round", ["contact.restitution=0.5"])
    t = case.tuyere
    system = DEMSystem.from_case(case, case.dem.step)
    R, rho = 0.00175, case.particles.density
    r_out = 0.5 * t.diameter + t.wall_thickness
    top = t.axis_height + r_out
    s = system.new_state([[0.5 * t.protrusion, top + R + 2e-4, 0.5 * case.domain.thickness]], R, rho)
    system.step(s, int(0.05 / case.dem.step))
    m, g = s.mass[0], 9.81
    load = system.wall_forces(s)["tuyere"]
    assert load[1] == pytest.approx(-m * g, rel=1e-3) and abs(load[0]) < 1e-3 * m * g
    young = lambda sec: 2.0 * sec.shear_modulus * (1.0 + sec.poisson_ratio)
    e_star = 1.0 / ((1 - case.particles.poisson_ratio**2) / young(case.particles)
                    + (1 - case.walls.poisson_ratio**2) / young(case.walls))
    delta = (m * g / (4.0 / 3.0 * e_star * math.sqrt(R))) ** (2.0 / 3.0)
    assert s.position[0, 1] == pytest.approx(top + R - delta, abs=0.05 * delta)


def test_cold_model_round_checks_and_a_pipe_too_wide_is_one_line(capsys):
    main(["check", "cold-model-round"])
    out = capsys.readouterr().out
    assert "valid" in out and "warning" not in out
    err = check_error("cold-model-round", ["tuyere.wall_thickness=0.005"], capsys)
    assert "outer diameter: 0.02 m is wider than domain.thickness" in err


def test_the_pictures_and_the_void_seed_see_the_pipes_outer_size():
    """What reads the tuyere's size across its axis (the rendered frames' solid, the void's seed radius, the
    packing's exclusion, the pictures) takes the round pipe's outer diameter, not the square's default side."""
    from tuyere.morphology.render import View, render_frame
    from tuyere.runner import run_seed_radius

    case = load_case("cold-model-round")
    t = case.tuyere
    assert t.outer == pytest.approx(0.012) and t.outer < t.side  # the schema's square default is 88.6 mm
    assert run_seed_radius(case) == pytest.approx(0.006 + 2 * case.particles.radius_max)
    view = View.from_case(case)
    image = render_frame(np.zeros((0, 3)), np.zeros(0), view=view, tuyere=t, domain=case.domain)
    col, row = view.to_pixel(np.full(2, 0.5 * t.protrusion), t.axis_height + np.array([0.0055, 0.0075]))
    inside, outside = (image[int(r), int(c)] for c, r in zip(col, row))
    assert not np.array_equal(inside, outside)  # the solid ends at the pipe's outer radius, 6 mm


def test_a_stress_free_tuyere_is_frictionless_square_or_round():
    """``walls.stress_free`` takes the sliding and rolling friction off the tuyere, the square's box wall
    and the round's mesh alike (`Case.wall_friction`), and leaves the other walls the material's."""
    from tuyere.particles.system import slot_walls

    for name in ("cold-model", "cold-model-round"):  # the square tip and the round pipe
        case = load_case(name, ['walls.stress_free=["tuyere"]'])
        material = (case.contact.friction_wall, case.rolling_friction_wall)
        assert material[0] > 0 and case.wall_friction("tuyere") == (0.0, 0.0)
        walls = {w.name: (w.friction, w.rolling_friction) for w in slot_walls(case)}
        meshes = {m.name: (m.friction, m.rolling_friction) for m in case_meshes(case, "settle")}
        tuyere = walls.get("tuyere", meshes.get("tuyere"))
        assert tuyere == (0.0, 0.0) and walls["left"] == walls["floor"] == material


def test_the_charge_is_clear_of_the_round_tuyere():
    """The packing keeps every sphere of cold-model-round's charge off and out of the pipe's closed cylinder
    (it once took only the ``[[walls.mesh]]`` into account, and 67 of the 43 000 spheres were packed inside
    the pipe, where they stayed through the settle): no centre within R_o + R of the axis over the pipe's
    length, or within R of the tip's disk."""
    from tuyere.particles.packing import pack

    case = load_case("cold-model-round")
    t, d = case.tuyere, case.domain
    state = pack(case)
    p, r = state.position, state.radius
    rho = np.hypot(p[:, 1] - t.axis_height, p[:, 2] - 0.5 * d.thickness)
    along = p[:, 0] <= t.protrusion
    assert state.count == case.particles.count
    assert np.all(rho[along] >= t.outer / 2 + r[along])
    tip = ~along & (rho < t.outer / 2)
    assert np.all(p[tip, 0] - t.protrusion >= r[tip])
