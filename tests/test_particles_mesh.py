"""Triangle-mesh walls (`tuyere.particles.mesh`): the contact against analytic results, and the STL checks."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
import tomli_w
import trimesh

from conftest import numba_threads
from tuyere.case import load_case
from tuyere.cli import main
from tuyere.particles import DEMSystem, ParticleState, Wall, load_state, pack, save_state
from tuyere.particles.mesh import MeshWall, winding_number

R, RHO, G = 0.005, 2500.0, 9.81


def _system(walls=(), meshes=(), *, friction=0.5, dt=1e-5, restitution=0.5, gravity=(0.0, -G, 0.0)):
    # Rayleigh step pi R sqrt(rho / G) / (0.1631 nu + 0.8766) = 0.27 ms: dt = 10 us is 4 % of it
    return DEMSystem.create(dt, lo=(0, -0.1, 0), hi=(0.2, 0.1, 0.2), radius_max=R, shear_modulus=1e7,
                            poisson_ratio=0.3, restitution=restitution, friction=friction, walls=walls,
                            meshes=meshes, gravity=gravity)


def _sheet(n, size=0.2, fan=False):
    """The square 0..size in x and z at y = 0, n x n cells of two triangles each (normals +y); or with
    ``fan`` the same square as a fan of 8 triangles around its centre vertex."""
    if fan:
        c = 0.5 * size
        ring = [(0, 0), (c, 0), (size, 0), (size, c), (size, size), (c, size), (0, size), (0, c)]
        v = np.array([(c, 0.0, c)] + [(x, 0.0, z) for x, z in ring])
        t = np.array([(0, 1 + (k + 1) % 8, 1 + k) for k in range(8)])
        return v, t
    g = np.linspace(0.0, size, n + 1)
    v = np.array([(x, 0.0, z) for x in g for z in g])
    at = lambda i, j: i * (n + 1) + j
    t = [tri for i in range(n) for j in range(n)
         for tri in ((at(i, j), at(i, j + 1), at(i + 1, j)), (at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)))]
    return v, np.array(t)


def test_the_sheet_faces_up():
    v, t = _sheet(3)
    assert np.allclose(MeshWall("m", v, t, 0.5).normals, (0, 1, 0))
    v, t = _sheet(1, fan=True)
    assert np.allclose(MeshWall("m", v, t, 0.5).normals, (0, 1, 0))


def test_a_drop_on_a_mesh_floor_rebounds_as_on_a_plane():
    """A sphere dropped at 1 m/s on a triangle's face, and on a vertex shared by eight triangles, moves as
    on the plane y = 0 to round-off (the face contact is the plane's arithmetic; on the vertex the normal
    (x - q)/|x - q| has round-off components off y)."""
    plane = _system([Wall.plane("floor", (0, 0, 0), (0, 1, 0), friction=0.5)])
    for fan, x0 in ((False, (0.1031, 0.1012)), (True, (0.1, 0.1))):
        mesh = _system(meshes=[MeshWall("floor", *_sheet(8, fan=fan), friction=0.5)])
        paths = []
        for system in (plane, mesh):
            s = system.new_state([[x0[0], R + 1e-4, x0[1]]], R, RHO, velocity=[[0.3, -1.0, 0.0]],
                                 angular_velocity=[[0.0, 0.0, 20.0]])
            path = []
            for _ in range(30):  # 6 ms: the contact (~0.15 ms) and the rebound
                system.step(s, 20)
                path.append(np.concatenate([s.position[0], s.velocity[0], s.angular_velocity[0]]))
            paths.append(np.array(path))
        assert paths[0][:, 4].max() > 0.3  # it rebounded (e = 0.5)
        np.testing.assert_allclose(paths[1], paths[0], rtol=0, atol=1e-12)
        assert np.array_equal(paths[1], paths[0]) or fan


def test_a_sphere_sliding_across_triangles_moves_as_on_a_plane():
    """Launched sliding (0.5 m/s, backspin) across a floor of 5 mm cells (two triangles each), a sphere
    crosses some twenty shared edges while it slides and then rolls: as on the plane y = 0 to the bit,
    the face contact being the plane's arithmetic and the spring passed on to the next triangle."""
    plane = _system([Wall.plane("floor", (0, 0, 0), (0, 1, 0), friction=0.3)])
    mesh = _system(meshes=[MeshWall("floor", *_sheet(40), friction=0.3)])
    states = [system.new_state([[0.0531, R - 2e-6, 0.1012]], R, RHO, velocity=[[0.5, 0.0, 0.05]],
                               angular_velocity=[[0.0, 0.0, 40.0]]) for system in (plane, mesh)]
    for system, s in zip((plane, mesh), states):
        system.step(s, 10000)  # 0.1 s: slips for ~0.08 s (0.5 m/s of slip at mu g), then rolls
    a, b = states
    assert b.position[0, 0] - 0.0531 > 0.03 and a.builds > 10
    for name in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), (name, getattr(a, name), getattr(b, name))


def _incline(theta, n=40, length=0.2):
    """The sheet tilted by theta about z: it falls along +x, normal (sin, cos, 0)."""
    v, t = _sheet(n, length)
    c, s = math.cos(theta), math.sin(theta)
    x = v[:, 0]
    return np.column_stack([x * c, -x * s + 0.05, v[:, 2]]), t


@pytest.mark.parametrize("theta_deg, mu", [(20.0, 0.5), (30.0, 0.1)])
def test_a_sphere_rolls_or_slides_down_a_triangulated_incline(theta_deg, mu):
    """Below the slip angle (tan theta < 7/2 mu) a sphere rolls without slip, a = 5/7 g sin theta; above
    it slides, a = g (sin theta - mu cos theta). Over 10 mm or more of triangles of 5 mm: it crosses shared
    edges (and their diagonals). Margins: the normal settling is over in ~ 1 ms (damped Hertz, e = 0.5,
    contact time 0.15 ms), measured from 20 ms on; a spring that restarts on the next triangle slips the
    sphere by F/k_t ~ 1e-7 m per crossing, 1e-4 of the travel: 1 %."""
    theta = math.radians(theta_deg)
    mesh = MeshWall("incline", *_incline(theta), friction=mu)
    system = _system(meshes=[mesh], friction=mu)
    n = np.array([math.sin(theta), math.cos(theta), 0.0])
    along = np.array([math.cos(theta), -math.sin(theta), 0.0])
    x0 = np.array([0.0, 0.05, 0.1031]) + 0.02 * along + R * n
    s = system.new_state([x0], R, RHO)
    system.step(s, 2000)
    v1, t1 = s.velocity[0] @ along, s.time
    system.step(s, 8000)
    v2, t2 = s.velocity[0] @ along, s.time
    a = (v2 - v1) / (t2 - t1)
    rolling = math.tan(theta) < 3.5 * mu
    expect = 5 / 7 * G * math.sin(theta) if rolling else G * (math.sin(theta) - mu * math.cos(theta))
    assert a == pytest.approx(expect, rel=0.01)
    assert (s.position[0] - x0) @ along > 0.01  # over two cells of 5 mm: crossed edges and diagonals
    spin = -s.angular_velocity[0, 2] * R  # rolling along +x spins about -z
    if rolling:
        assert spin == pytest.approx(v2, rel=0.01)
    else:
        assert spin < 0.9 * v2
    assert system.wall_forces(s)["incline"] @ n == pytest.approx(-s.mass[0] * G * math.cos(theta), rel=0.01)


@pytest.mark.parametrize("where", ["edge", "vertex"])
def test_a_sphere_on_a_shared_edge_or_vertex_carries_its_weight_once(where):
    """At rest on an edge shared by two triangles (the diagonal of a cell), or on the vertex of a fan of
    eight, the mesh carries m g; and the overlap is one contact's, (3 m g / (4 E* sqrt R))^(2/3): the same
    load on k contacts would sit at k^(-2/3) of it (0.63 on two, 0.25 on eight). Settled over 50 ms,
    some 300 contact times of a damped (e = 0.5) Hertz contact: 1e-3."""
    verts, tris = _sheet(1, fan=True) if where == "vertex" else _sheet(4)
    system = _system(meshes=[MeshWall("floor", verts, tris, friction=0.5)])
    x, z = (0.1, 0.1) if where == "vertex" else (0.075, 0.075)  # (0.075, 0.075): on the diagonal of a cell
    s = system.new_state([[x, R, z]], R, RHO)
    system.step(s, 5000)
    m = s.mass[0]
    load = system.wall_forces(s)["floor"]
    np.testing.assert_allclose(load, (0.0, -m * G, 0.0), rtol=0, atol=1e-3 * m * G)
    overlap = (3 * m * G / (4 * system.wall_modulus * math.sqrt(R))) ** (2 / 3)
    assert R - s.position[0, 1] == pytest.approx(overlap, rel=1e-3)


def _fold(alpha, sign):
    """Two strips y = sign |x - 0.1| tan(alpha) meeting along z at x = 0.1 (a ridge: sign -1; a
    valley: +1), two cells of two triangles per strip, normals up."""
    xs, zs = (0.05, 0.1, 0.15), (0.0, 0.1, 0.2)
    v = np.array([(x, sign * abs(x - 0.1) * math.tan(alpha), z) for x in xs for z in zs])
    at = lambda i, j: 3 * i + j
    t = [tri for i in range(2) for j in range(2)
         for tri in ((at(i, j), at(i, j + 1), at(i + 1, j)), (at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)))]
    return v, np.array(t)


@pytest.mark.parametrize("shape", ["ridge", "valley"])
def test_a_ridge_is_one_contact_and_a_valley_two(shape):
    """On a convex ridge (faces at 20 degrees) a sphere above the ridge edge rests on that edge, one
    contact along the vertical: the overlap of one Hertz contact under m g. In a concave valley (no
    friction) it rests on both faces, each pushing F = m g / (2 cos alpha) along its normal: each overlap is Hertz's under F,
    the centre at (R - delta) / cos alpha. Settled over 50 ms (as the edge/vertex test): 1e-3."""
    alpha = math.radians(20.0)
    ridge = shape == "ridge"  # frictionless in the valley: friction would carry part of the weight along the faces
    system = _system(meshes=[MeshWall("fold", *_fold(alpha, -1 if ridge else 1), friction=0.5 if ridge else 0.0)])
    y0 = R if ridge else R / math.cos(alpha)
    s = system.new_state([[0.1, y0, 0.1031]], R, RHO)
    system.step(s, 5000)
    m = s.mass[0]
    hertz = lambda f: (3 * f / (4 * system.wall_modulus * math.sqrt(R))) ** (2 / 3)
    np.testing.assert_allclose(system.wall_forces(s)["fold"], (0.0, -m * G, 0.0), rtol=0, atol=1e-3 * m * G)
    if ridge:
        assert R - s.position[0, 1] == pytest.approx(hertz(m * G), rel=1e-3)
    else:
        gap = s.position[0, 1] * math.cos(alpha)  # the centre's distance to each face
        assert R - gap == pytest.approx(hertz(m * G / (2 * math.cos(alpha))), rel=1e-3)
    assert s.position[0, 0] == pytest.approx(0.1, abs=1e-9)


@pytest.mark.parametrize("axis, u, steps", [(0, 0.1, 3000), (2, 1.0, 25000)])
def test_a_translating_mesh_carries_a_resting_sphere(axis, u, steps):
    """A sheet moving at u under a sphere at rest: friction mu m g drags its bottom along until the
    contact point moves with the sheet, v + omega x (-R e_y) = u; the same impulse J gives m v = J and
    I omega = R J, so |omega| R = 5/2 v and v = 2/7 u, then no slip (no rolling friction). Along x
    (0.1 m/s, 30 ms) the slip lasts 2/7 u / (mu g) = 6 ms and the sheet moves 3 mm, 6 skins: rebuilt on its
    drift. Along z (1 m/s, 0.25 s) the sheet, as wide as the periodic slot, moves 0.25 m > lz = 0.2 m:
    its images carry the contact on."""
    velocity = np.zeros(3)
    velocity[axis] = u
    system = _system(meshes=[MeshWall("belt", *_sheet(4), friction=0.5, velocity=tuple(velocity))])
    s = system.new_state([[0.05, R, 0.1]], R, RHO)
    system.step(s, steps)
    v, w = s.velocity[0], s.angular_velocity[0]
    contact_point = v + np.cross(w, (0.0, -R, 0.0))
    np.testing.assert_allclose(contact_point, velocity, rtol=0, atol=1e-3 * u)
    np.testing.assert_allclose(v, 2 / 7 * velocity, rtol=0, atol=1e-2 * u)
    assert system.wall_forces(s)["belt"][1] == pytest.approx(-s.mass[0] * G, rel=1e-3)


def test_a_clump_rests_on_a_mesh_as_a_sphere_does():
    """Clumps' sub-spheres go through the same kernels: a one-sphere clump at rest on the fan's vertex
    loads the mesh with its weight, and sits at the sphere's overlap (as the edge/vertex test, 1e-3)."""
    system = _system(meshes=[MeshWall("floor", *_sheet(1, fan=True), friction=0.5)])
    volume = 4 / 3 * math.pi * R**3
    s = ParticleState.create_clumps([[0.1, R, 0.1]], [[1.0, 0, 0, 0]], offset=[[0.0, 0, 0]], radius=[R],
                                    share=[volume], start=[0, 1], inertia=[[0.4 * volume * R**2] * 3],
                                    density=RHO)
    system.step(s, 5000)
    m = s.bodies.mass[0]
    np.testing.assert_allclose(system.wall_forces(s)["floor"], (0.0, -m * G, 0.0), rtol=0, atol=1e-3 * m * G)
    overlap = (3 * m * G / (4 * system.wall_modulus * math.sqrt(R))) ** (2 / 3)
    assert R - s.bodies.position[0, 1] == pytest.approx(overlap, rel=1e-3)


def test_a_run_on_a_moving_mesh_resumes_bit_for_bit(tmp_path):
    """Saved and reloaded half way, a few spheres rolling and bouncing on a translating triangulated
    incline continue as the run that was not stopped, to the bit (the near-triangle list and its springs
    are in the file)."""
    theta = math.radians(20.0)
    system = _system(meshes=[MeshWall("incline", *_incline(theta), friction=0.5, velocity=(0.0, 0.0, 0.05))])
    n = np.array([math.sin(theta), math.cos(theta), 0.0])
    along = np.array([math.cos(theta), -math.sin(theta), 0.0])
    x0 = np.array([[0.0, 0.05, z] for z in (0.0512, 0.0831, 0.1107)]) + 0.0303 * along + R * n
    a = system.new_state(x0, R, RHO, velocity=[[0.0, 0.0, 0.1 * k] for k in range(3)])
    system.step(a, 1000)
    b = a.copy()
    system.step(a, 1000)
    save_state(tmp_path / "s.h5", b)
    b = load_state(tmp_path / "s.h5")
    assert b.mesh_contacts.offsets[-1] > 0 and np.abs(b.mesh_contacts.shear).max() > 0
    system.step(b, 1000)
    for name in ("position", "velocity", "angular_velocity", "ids"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


# ----------------------------------------------------------------- the loader's checks

def _case_with_mesh(tmp_path, mesh: trimesh.Trimesh, **entry):
    """A tiny case file in tmp_path with one mesh wall (its STL beside it)."""
    mesh.export(tmp_path / "m.stl")
    data = tomllib.loads(load_case("tiny").to_toml())
    data["walls"]["mesh"] = [dict(name="obstacle", file="m.stl", **entry)]
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def _cube(centre=(0.3, 0.3, 0.02), side=0.02):
    box = trimesh.creation.box(extents=(side, side, side))
    box.apply_translation(centre)
    return box


def _check(path, capsys):
    """`tuyere check path` as the command line runs it (`tuyere.cli.main`): (exit code, stdout + stderr)."""
    try:
        main(["check", str(path)])
        code = 0
    except SystemExit as err:
        code = err.code
    out = capsys.readouterr()
    return code, out.out + out.err


def test_a_good_mesh_passes_tuyere_check_and_is_a_wall_of_the_case(tmp_path, capsys):
    path = _case_with_mesh(tmp_path, _cube(), closed=True, friction=0.3)
    code, output = _check(path, capsys)
    assert code == 0, output
    case = load_case(path)
    (mesh,) = DEMSystem.from_case(case, 1e-5).meshes
    assert mesh.name == "obstacle" and mesh.friction == 0.3 and mesh.closed and len(mesh.triangles) == 12
    # the file's path is kept absolute: the case written into a run folder finds it from there
    copy = tmp_path / "run" / "case.toml"
    copy.parent.mkdir()
    copy.write_text(case.to_toml())
    assert load_case(copy).walls.mesh[0].file == str(tmp_path / "m.stl")


@pytest.mark.parametrize("bad, message", [
    ("open", "not watertight"),
    ("inverted", "inverted normals"),
    ("degenerate", "degenerate (zero-area) triangles"),
    ("outside", "outside the particle domain"),
    ("missing", "no such STL file"),
    ("unreadable", "not a readable STL file"),
])
def test_a_bad_mesh_is_one_line_from_tuyere_check(tmp_path, capsys, bad, message):
    cube = _cube()
    if bad == "open":
        cube = trimesh.Trimesh(cube.vertices, cube.faces[:-2])
    elif bad == "inverted":
        cube.invert()
    elif bad == "degenerate":
        extra = np.array([[0.3, 0.35, 0.02], [0.31, 0.35, 0.02], [0.32, 0.35, 0.02]])
        cube = trimesh.Trimesh(np.vstack([cube.vertices, extra]), np.vstack([cube.faces, [[8, 9, 10]]]),
                               process=False)
    elif bad == "outside":
        cube = _cube(centre=(0.3, 0.3, 0.04))  # the tiny slot is 0.0443 m thick
    path = _case_with_mesh(tmp_path, cube, closed=bad != "degenerate")
    if bad == "missing":
        (tmp_path / "m.stl").unlink()
    elif bad == "unreadable":
        (tmp_path / "m.stl").write_bytes(b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 1 2\n")
    code, output = _check(path, capsys)
    assert code == 2, output
    lines = output.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "obstacle" in lines[0], output


@pytest.mark.parametrize("shape", ["sphere", "dimer"])
def test_the_charge_keeps_clear_of_a_mesh_and_out_of_a_closed_one(tmp_path, shape):
    """A closed box (50 x 50 x 40 mm, in the charge region of the tiny slot, 44.3 mm thick): no particle
    of the packing touches its faces or lies inside it (the winding number: 1 inside, 0 outside)."""
    box = trimesh.creation.box(extents=(0.05, 0.05, 0.04))
    box.apply_translation((0.3, 0.06, 0.022))
    path = _case_with_mesh(tmp_path, box, closed=True)
    (mesh,) = DEMSystem.from_case(load_case(path), 1e-5).meshes
    w = winding_number(np.array([[0.3, 0.06, 0.022], [0.3, 0.2, 0.022]]), mesh.vertices, mesh.triangles)
    np.testing.assert_allclose(w, (1.0, 0.0), atol=1e-12)
    state = pack(load_case(path, [f"particles.shape='{shape}'"] if shape != "sphere" else []))
    lo, hi = np.array([0.275, 0.035, 0.002]), np.array([0.325, 0.085, 0.042])
    gap = np.linalg.norm(state.position - np.clip(state.position, lo, hi), axis=1)
    assert np.all(gap >= state.radius * (1 - 1e-9))
    assert np.any(gap < 3 * state.radius)  # the charge reaches the cube


def test_a_changed_state_keeps_the_mesh_springs():
    """A sphere rolling down a triangulated incline holds its static friction (2/7 m g sin theta) in its
    mesh spring; removing another sphere (`ParticleState.changed`, a discharge) keeps that spring, so
    the sphere rolls on as if nothing had changed: to round-off (the list is rebuilt at another step).
    A spring restarted from zero would let it slip by ~F/k_t, 1e-7 m, at once."""
    theta = math.radians(20.0)
    system = _system(meshes=[MeshWall("incline", *_incline(theta), friction=0.5)])
    n = np.array([math.sin(theta), math.cos(theta), 0.0])
    along = np.array([math.cos(theta), -math.sin(theta), 0.0])
    x0 = np.array([0.0, 0.05, 0.1031]) + 0.02 * along + R * n
    runs = [system.new_state([x0, x0 + 0.05 * n], R, RHO) for _ in range(2)]  # the second sphere off the mesh
    for s in runs:
        system.step(s, 2000)
    runs[1] = runs[1].changed(np.arange(2) == np.flatnonzero(runs[1].ids == 0)[0],
                              system.new_state(np.zeros((0, 3)), R, RHO, chunks=runs[1].chunk.shape[0] - 1))
    for s in runs:
        system.step(s, 2000)
    a, b = runs[0].position[runs[0].ids == 0][0], runs[1].position[0]
    assert np.linalg.norm(b - a) < 1e-12 and (b - x0) @ along > 0.001


@pytest.mark.threads
def test_the_parallel_near_triangle_list_is_the_brute_force_one_and_any_thread_count_steps_alike():
    """A bed above `PARALLEL_MESH_BUILD_FROM` builds its near-triangle list in parallel row ranges: each
    sphere's row lists exactly the triangles (in each z image) within R + skin/2 of its centre (a mesh at
    rest, no cohesion: `test_a_mesh_at_rest_lists_half_the_skin_and_steps_as_with_all_of_it`), as a brute
    search over all triangles finds them; and stepped on one thread the bed is bit for bit the
    two-thread one (the list and the pair chunks do not depend on the thread count)."""
    from tuyere.particles import _kernels

    r, n_side = 0.0015, 50
    assert n_side**2 >= _kernels.PARALLEL_MESH_BUILD_FROM
    v, t = _sheet(16)
    system = DEMSystem.create(1e-5, lo=(0, -0.1, 0), hi=(0.2, 0.1, 0.2), radius_max=r, shear_modulus=1e7,
                              poisson_ratio=0.3, restitution=0.5, friction=0.5,
                              meshes=[MeshWall("floor", v, t, friction=0.5)], gravity=(0.0, -G, 0.0))
    rng = np.random.default_rng(5)
    g = (np.arange(n_side) + 0.5) * 0.2 / n_side
    x, z = np.meshgrid(g, g, indexing="ij")
    y = r + rng.uniform(-0.2, 0.4, x.size) * r  # some touching, some within skin, some beyond
    a = system.new_state(np.stack([x.ravel(), y, z.ravel()], 1), r, RHO,
                         velocity=rng.normal(0, 0.05, (x.size, 3)))
    a.chunk, a.span = np.zeros(3, np.int64), np.zeros(2, np.int64)  # two force chunks, any thread count
    system.prepare(a)
    mc, ntri, lz = a.mesh_contacts, len(t), 0.2
    corners = v[t]
    for i in rng.choice(a.count, 400, replace=False):  # (a sample: the brute search is slow in Python)
        row = mc.entries[mc.offsets[i]:mc.offsets[i + 1]]
        found = set()
        for img in (-1, 0, 1):
            shifted = corners + np.array([0.0, 0.0, img * lz])
            q = trimesh.triangles.closest_point(shifted, np.repeat(a.position[i][None], ntri, 0))
            near = np.flatnonzero(np.linalg.norm(q - a.position[i], axis=1) < a.radius[i] + system.skin / 2)
            found |= {int(k + ntri * (img + _kernels.IMAGE_BIAS)) for k in near}
        assert sorted(row.tolist()) == sorted(found), i
    assert np.diff(mc.offsets).max() >= 2  # rows of several triangles: the list is not trivially empty
    b = a.copy()
    system.step(a, 300)
    with numba_threads(1):
        system.step(b, 300)
    assert a.builds > 1  # rebuilt while stepping
    for name in ("position", "velocity", "angular_velocity", "ids"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_a_mesh_at_rest_lists_half_the_skin_and_steps_as_with_all_of_it():
    """A build lists a mesh at rest's triangles within R + reach + h of a sphere, h = (skin - reach)/2 the
    drift that triggers the next build: no triangle beyond comes within reach before it. A moving mesh's
    within R + skin (the two close by up to 2 h). The shorter list steps bit for bit as the whole skin's:
    the triangles it leaves out are apart at every step."""
    v, t = _sheet(16)
    rest = MeshWall("floor", v, t, friction=0.5)
    moving = MeshWall("belt", v + np.array([0.0, -0.05, 0.0]), t, friction=0.5, velocity=(0.1, 0.0, 0.0))
    system = _system(meshes=[rest, moving])
    assert system._kernel_system().mesh.near.tolist() == [system.skin / 2, system.skin]
    rng = np.random.default_rng(8)
    g = (np.arange(20) + 0.5) * 0.2 / 20
    x, z = np.meshgrid(g, g, indexing="ij")
    y = R + rng.uniform(-0.05, 0.3, x.size) * R  # touching, within skin/2, within skin, beyond
    a = system.new_state(np.stack([x.ravel(), y, z.ravel()], 1), R, RHO, velocity=rng.normal(0, 0.05, (x.size, 3)))
    whole = _system(meshes=[rest, moving])
    ks = whole._kernel_system()
    whole._cache["system"] = ks._replace(mesh=ks.mesh._replace(near=np.full(2, whole.skin)))
    b = a.copy()
    system.prepare(a)
    whole.prepare(b)
    assert a.mesh_contacts.offsets[-1] < b.mesh_contacts.offsets[-1]  # the shorter list
    system.step(a, 2000)
    whole.step(b, 2000)
    assert a.builds > 1 and a.builds == b.builds
    for name in ("position", "velocity", "angular_velocity"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
