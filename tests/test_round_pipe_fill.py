"""validation/round-pipe-fill: the STL LIGGGHTS reads is the closed cylinder tuyere's particles see, and the
LIGGGHTS charge file holds tuyere's charge."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from tuyere.particles.mesh import read_stl

_spec = importlib.util.spec_from_file_location(
    "round_pipe_fill", Path(__file__).parents[1] / "validation" / "round-pipe-fill" / "run.py")
rpf = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rpf)


def test_the_exported_stl_is_the_pipe_the_particles_see(tmp_path):
    """Written and read back with tuyere's own reader (closed: watertight, consistent, outward): the same
    vertices and triangles as `round_tuyere`, to the STL's 17 digits; a closed polygonal prism along x from the
    left wall (x = 0) to the tip (x = protrusion) about (axis_height, thickness / 2), its side faces at the
    pipe's outer radius R_o = D/2 + wall_thickness = 6 mm from the axis."""
    case = rpf.load_case(1)
    t, d = case.tuyere, case.domain
    pipe = rpf.pipe_mesh(case)
    path = tmp_path / "pipe.stl"
    rpf.write_stl(pipe, path)
    vertices, triangles = read_stl(path, closed=True, name="pipe")
    # the same triangles (as sets of corner coordinates; the reader renumbers the vertices)
    key = lambda v, tri: sorted(tuple(sorted(map(tuple, np.round(v[k], 15)))) for k in tri)
    assert key(vertices, triangles) == key(pipe.vertices, pipe.triangles)
    axis = np.array([t.axis_height, 0.5 * d.thickness])
    assert vertices[:, 0].min() == 0.0 and vertices[:, 0].max() == pytest.approx(t.protrusion, abs=1e-15)
    corners = vertices[vertices[:, 0] > 0]
    rc = np.hypot(*(corners[:, 1:] - axis).T)
    n = int(np.sum(rc > 0.5 * rc.max()))  # the tip ring's corners (its centre vertex aside)
    r_out = 0.5 * t.diameter + t.wall_thickness
    assert r_out == pytest.approx(0.006)
    np.testing.assert_allclose(rc[rc > 0.5 * rc.max()] * math.cos(math.pi / n), r_out, rtol=1e-12)
    info = rpf.pipe_figures(path)
    assert info["watertight"] and info["winding_consistent"]
    assert info["volume_m3"] == pytest.approx(n * r_out**2 * math.tan(math.pi / n) * t.protrusion, rel=1e-12)


def test_the_liggghts_charge_is_tuyeres(tmp_path):
    """cloud.data (read_data, atom_style granular: id type diameter density x y z) holds `pack`'s spheres in id
    order, diameters and positions to 17 digits, all clear of the pipe."""
    from tuyere.particles.packing import pack

    case = rpf.load_case(1)
    state = pack(case)
    rpf.write_cloud(state, case, tmp_path / "cloud.data")
    lines = (tmp_path / "cloud.data").read_text().splitlines()
    rows = np.array([line.split() for line in lines[lines.index("Atoms") + 2:]], float)
    order = np.argsort(state.ids)
    assert len(rows) == case.particles.count
    np.testing.assert_array_equal(rows[:, 0], np.arange(1, len(rows) + 1))
    np.testing.assert_array_equal(rows[:, 2], 2 * state.radius[order])
    np.testing.assert_array_equal(rows[:, 4:7], state.position[order])
    assert np.all(rows[:, 3] == case.particles.density)
