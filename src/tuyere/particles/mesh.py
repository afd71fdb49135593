"""Triangle-mesh walls of the particles: STL files read and checked, and their kernel form.

A `MeshWall` is a triangle surface with its own friction and rolling friction (the moduli are the
box walls', ``walls.shear_modulus`` and ``walls.poisson_ratio``), translating at a constant
velocity u: at time t (`ParticleState.time`) its vertices are x_v + u t, and a contact's relative
velocity is v_i - u. Vertices are shared between triangles (trimesh merges duplicates on reading):
the shared vertex indices are the adjacency the contact rule uses (`_kernels._counted`).

The sphere-triangle contact, the rule that counts a contact on a shared edge or vertex once, the
triangle grid and the costs are in docs/dem.md, "Mesh walls".
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import math

import numpy as np
from numba import njit

from tuyere.errors import CaseError
from tuyere.particles import _kernels


@dataclass(frozen=True, eq=False)
class MeshWall:
    """A triangle-mesh wall: ``vertices`` (V, 3) m at t = 0, ``triangles`` (T, 3) vertex indices,
    friction mu_s and rolling friction mu_r, ``velocity`` u (m/s) of its translation; ``closed``: a
    watertight surface with outward normals (the packing keeps its inside empty)."""

    name: str
    vertices: np.ndarray
    triangles: np.ndarray
    friction: float
    rolling_friction: float = 0.0
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    closed: bool = False

    @property
    def normals(self) -> np.ndarray:
        """(T, 3) unit normals n = (b - a) x (c - a) / |...| (counter-clockwise abc seen from n's side)."""
        v = self.vertices[self.triangles]
        n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        return n / np.linalg.norm(n, axis=1)[:, None]

    @classmethod
    def from_stl(cls, name, path, *, friction, rolling_friction=0.0, velocity=(0.0, 0.0, 0.0), scale=1.0,
                 closed=False, lo=None, hi=None) -> MeshWall:
        """Read and check the STL file ``path`` (`read_stl`), vertices times ``scale`` (the file's unit in
        m); with ``lo``, ``hi`` (m) the mesh must lie in that box (the particle domain)."""
        vertices, triangles = read_stl(path, scale=scale, closed=closed, name=name)
        if lo is not None:
            check_inside(name, vertices, lo, hi)
        return cls(name, vertices, triangles, float(friction), float(rolling_friction),
                   tuple(float(x) for x in velocity), bool(closed))


def read_stl(path, *, scale=1.0, closed=False, name="mesh") -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) m and triangles (T, 3) int64 of an ASCII or binary STL file, duplicates merged.

    Raises `CaseError` (one line naming the mesh and the file) for a missing or unreadable file, a
    degenerate triangle (area below 1e-12 of the bounding box's diagonal squared, or two corners one
    vertex), and with ``closed``: a surface that is not watertight, one whose winding is inconsistent,
    or one whose normals point inwards (a negative enclosed volume).
    """
    import trimesh

    where = f"walls.mesh {name!r}: {path}"
    if not Path(path).is_file():
        raise CaseError(f"{where}: no such STL file")
    try:
        mesh = trimesh.load_mesh(str(path), file_type="stl", process=True)
    except Exception as err:  # noqa: BLE001 (trimesh raises many kinds on a bad file)
        raise CaseError(f"{where}: not a readable STL file ({type(err).__name__}: {err})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise CaseError(f"{where}: not a readable STL file (no triangles)")
    vertices = np.asarray(mesh.vertices, np.float64) * float(scale)
    triangles = np.asarray(mesh.faces, np.int64)
    v = vertices[triangles]
    area = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1)
    diagonal2 = float(np.sum(np.ptp(vertices, axis=0) ** 2))
    bad = np.flatnonzero(area <= 1e-12 * diagonal2)
    if bad.size:
        raise CaseError(f"{where}: {bad.size} degenerate (zero-area) triangles, the first triangle {bad[0]} "
                        f"at {v[bad[0]].mean(axis=0).round(6).tolist()} m")
    if closed:
        if not mesh.is_watertight:
            raise CaseError(f"{where}: not watertight (walls.mesh closed = true: every edge shared by two triangles)")
        if not mesh.is_winding_consistent:
            raise CaseError(f"{where}: inconsistent winding (neighbouring triangles face opposite ways)")
        if mesh.volume < 0:
            raise CaseError(f"{where}: inverted normals (a closed mesh of negative volume {mesh.volume * scale**3:.3g} "
                            "m^3: its normals point inwards)")
    return vertices, triangles


def check_inside(name, vertices, lo, hi) -> None:
    """A `CaseError` unless every vertex lies in the box lo..hi (m; 1e-9 of the box's size of slack)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    tol = 1e-9 * float(np.max(hi - lo))
    vmin, vmax = vertices.min(axis=0), vertices.max(axis=0)
    if np.any(vmin < lo - tol) or np.any(vmax > hi + tol):
        raise CaseError(f"walls.mesh {name!r}: outside the particle domain (the mesh spans "
                        f"{vmin.round(6).tolist()} .. {vmax.round(6).tolist()} m, the domain "
                        f"{lo.tolist()} .. {hi.tolist()} m)")


STAGES = ("settle", "blast")


def case_meshes(case, stage: str) -> list[MeshWall]:
    """The ``[[walls.mesh]]`` of a case that are walls in ``stage`` ("settle": the packing and the settle;
    "blast"), those of ``during = "always"`` or ``stage``, in the case's order, read and checked (the domain
    0..length, 0..height, 0..thickness); friction and rolling friction default to the walls'
    (``contact.friction_wall``, ``case.rolling_friction_wall``). A protruding round tuyere
    (``tuyere.shape = "round"``) comes last, as `round_tuyere`."""
    if stage not in STAGES:
        raise ValueError(f"stage: one of {STAGES} expected, got {stage!r}")
    d = case.domain
    pick = lambda x, default: default if x is None else x
    meshes = [MeshWall.from_stl(m.name, m.file, friction=pick(m.friction, case.contact.friction_wall),
                                rolling_friction=pick(m.rolling_friction, case.rolling_friction_wall),
                                velocity=m.velocity, scale=m.scale, closed=m.closed, lo=(0.0, 0.0, 0.0),
                                hi=(d.length, d.height, d.thickness))
              for m in case.walls.mesh if m.during in ("always", stage)]
    t = case.tuyere
    if t.shape == "round" and t.protrusion > 0:
        mu, mur = case.wall_friction("tuyere")
        meshes.append(round_tuyere(case, friction=mu, rolling_friction=mur))
    return meshes


def stages_differ(case) -> bool:
    """Whether the settle's mesh walls and the blast's differ (a mesh of ``during`` "settle" or "blast"):
    the settled bed's near-triangle list then names the settle's triangles and must be dropped at the blast's
    start (`tuyere.particles.system.DEMSystem.drop_mesh_contacts`)."""
    return any(m.during != "always" for m in case.walls.mesh)


#: largest gap between the round tuyere's polygon and its circle, as a fraction of the smallest radius
TUYERE_SAGITTA = 0.01


def round_tuyere(case, *, friction, rolling_friction) -> MeshWall:
    """The round tuyere as the particles see it: a closed cylinder of the pipe's outer radius
    R_o = D/2 + wall_thickness along x from the left wall to the tip (the square box's role: the bore is
    the gas's, its blast keeps the particles out), about (y, z) = (axis_height, thickness / 2).

    The circle is a regular n-gon circumscribed about R_o (its sides touch the circle, so no particle
    comes closer to the axis than R_o), with n the least for which the corners stand out by at most
    `TUYERE_SAGITTA` of the smallest particle radius: R_o (1/cos(pi/n) - 1) <= f R_min.

    ``tuyere.placement = "front"``: the axis lies in the front wall z = 0 and the mesh is the half in z >= 0,
    closed by its flat face in that wall (`_half_tuyere`)."""
    d, t = case.domain, case.tuyere
    r_out = 0.5 * t.diameter + t.wall_thickness
    n = 8
    while r_out * (1.0 / math.cos(math.pi / n) - 1.0) > TUYERE_SAGITTA * case.particles.radius_min:
        n *= 2
    if t.half:
        return _half_tuyere(case, n // 2, r_out, friction=friction, rolling_friction=rolling_friction)
    rc = r_out / math.cos(math.pi / n)  # the corners' radius
    phi = 2.0 * math.pi * (np.arange(n) + 0.5) / n
    ring = np.stack([np.zeros(n), t.axis_height + rc * np.cos(phi), 0.5 * d.thickness + rc * np.sin(phi)], axis=1)
    tip = ring + (t.protrusion, 0.0, 0.0)
    centres = np.array([[0.0, t.axis_height, 0.5 * d.thickness], [t.protrusion, t.axis_height, 0.5 * d.thickness]])
    vertices = np.concatenate([ring, tip, centres])
    k, k1 = np.arange(n), (np.arange(n) + 1) % n
    c0, c1 = 2 * n, 2 * n + 1
    # counter-clockwise seen from outside: the side quads outward, the caps along -x (wall end) and +x (tip)
    triangles = np.concatenate([np.stack([k, k1, k1 + n], 1), np.stack([k, k1 + n, k + n], 1),
                                np.stack([np.full(n, c0), k1, k], 1), np.stack([np.full(n, c1), k + n, k1 + n], 1)])
    check_inside("tuyere", vertices, (0.0, 0.0, 0.0), (d.length, d.height, d.thickness))
    return MeshWall("tuyere", vertices, triangles.astype(np.int64), float(friction), float(rolling_friction),
                    closed=True)


def _half_tuyere(case, m: int, r_out: float, *, friction, rolling_friction) -> MeshWall:
    """The half of the round tuyere in z >= 0 (axis in the front wall z = 0): the half of the regular 2m-gon
    circumscribed about R_o whose corners lie at the angles k pi / m (k = 0..m; its sides touch the circle, its
    first and last corners in the wall), along x from the left wall to the tip; closed by the flat face in
    z = 0 and the two half-polygon caps (fans from the corner k = 0)."""
    d, t = case.domain, case.tuyere
    rc = r_out / math.cos(0.5 * math.pi / m)
    phi = math.pi * np.arange(m + 1) / m
    y, z = t.axis_height + rc * np.cos(phi), rc * np.sin(phi)
    z[[0, -1]] = 0.0  # exactly in the wall
    ring = np.stack([np.zeros(m + 1), y, z], axis=1)
    vertices = np.concatenate([ring, ring + (t.protrusion, 0.0, 0.0)])
    k = np.arange(m)
    n1 = m + 1  # the tip ring's offset
    # counter-clockwise seen from outside: the sides (z > 0) outward, the face in the wall along -z, the caps along
    # -x (wall end) and +x (tip); the ring runs from +y through +z to -y
    sides = np.concatenate([np.stack([k, k + 1, k + n1], 1), np.stack([k + 1, k + 1 + n1, k + n1], 1)])
    face = np.array([[0, m + n1, m], [0, n1, m + n1]])
    j = np.arange(1, m)
    caps = np.concatenate([np.stack([np.zeros(m - 1, np.int64), j + 1, j], 1),
                           np.stack([np.full(m - 1, n1), j + n1, j + 1 + n1], 1)])
    triangles = np.concatenate([sides, face, caps]).astype(np.int64)
    check_inside("tuyere", vertices, (0.0, 0.0, 0.0), (d.length, d.height, d.thickness))
    return MeshWall("tuyere", vertices, triangles, float(friction), float(rolling_friction), closed=True)


def kernel_mesh(meshes, cell: float, near_moving: float = 0.0, near_at_rest: float | None = None
                ) -> _kernels.Mesh | None:
    """The meshes as the kernels take them (`_kernels.Mesh`): their triangles in one array, a cell grid
    of spacing about ``cell`` (m, the particle grid's 2 R_max + skin) over their rest-frame bounding box,
    each triangle listed in the cells its bounding box meets. A build lists a moving mesh's triangles
    within R + ``near_moving`` of a sphere, a mesh at rest's within R + ``near_at_rest`` (m; default the
    same). No mesh: None (the kernels then compile no mesh path)."""
    if not meshes:
        return None
    vertices, triangles, normal, owner, start = [], [], [], [], 0
    for k, m in enumerate(meshes):
        vertices.append(np.asarray(m.vertices, float))
        triangles.append(np.asarray(m.triangles, np.int64) + start)
        normal.append(m.normals)
        owner.append(np.full(len(m.triangles), k, np.int64))
        start += len(m.vertices)
    v, t = np.concatenate(vertices).astype(float), np.concatenate(triangles).astype(np.int64)
    velocity = np.array([m.velocity for m in meshes], float).reshape(-1, 3)
    corners = v[t]
    tlo, thi = corners.min(axis=1), corners.max(axis=1)
    origin, top = tlo.min(axis=0) - 1e-9 * cell, thi.max(axis=0) + 1e-9 * cell
    shape = np.maximum(1, np.ceil((top - origin) / cell)).astype(np.int64)
    spacing = (top - origin) / shape
    first = np.clip(np.floor((tlo - origin) / spacing), 0, shape - 1).astype(np.int64)
    last = np.clip(np.floor((thi - origin) / spacing), 0, shape - 1).astype(np.int64)
    cells = [[] for _ in range(int(np.prod(shape)))]
    for k in range(len(t)):
        for cx in range(first[k, 0], last[k, 0] + 1):
            for cy in range(first[k, 1], last[k, 1] + 1):
                for cz in range(first[k, 2], last[k, 2] + 1):
                    cells[(cx * shape[1] + cy) * shape[2] + cz].append(k)
    cell_start = np.concatenate([[0], np.cumsum([len(c) for c in cells])]).astype(np.int64)
    cell_triangles = np.array([k for c in cells for k in c], np.int64)
    return _kernels.Mesh(
        triangles=t, normal=np.concatenate(normal).astype(float), corners=v[t].reshape(-1, 9),
        owner=np.concatenate(owner),
        friction=np.array([m.friction for m in meshes], float),
        rolling_friction=np.array([m.rolling_friction for m in meshes], float), velocity=velocity,
        speed=float(np.linalg.norm(velocity, axis=1).max()),
        near=np.where(np.linalg.norm(velocity, axis=1) > 0.0, float(near_moving),
                      float(near_moving if near_at_rest is None else near_at_rest)), origin=origin,
        spacing=spacing, shape=shape, cell_start=cell_start, cell_triangles=cell_triangles, first_cell=first,
        clock=np.zeros(1))


@njit(cache=True)
def winding_number(points, vertices, triangles):
    """(P,) generalized winding number of a closed surface about each point: 1 inside, 0 outside
    (outward normals). Sum over the triangles of their solid angle / 4 pi, tan(Omega / 2) =
    a . (b x c) / (|a||b||c| + (a . b)|c| + (a . c)|b| + (b . c)|a|), a, b, c the corners less the point
    (Van Oosterom and Strackee 1983). In scalar arithmetic (no temporary arrays: some 10^8
    point-triangle terms a second on one core)."""
    out = np.zeros(points.shape[0])
    for i in range(points.shape[0]):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        w = 0.0
        for t in range(triangles.shape[0]):
            ia, ib, ic = triangles[t, 0], triangles[t, 1], triangles[t, 2]
            ax, ay, az = vertices[ia, 0] - px, vertices[ia, 1] - py, vertices[ia, 2] - pz
            bx, by, bz = vertices[ib, 0] - px, vertices[ib, 1] - py, vertices[ib, 2] - pz
            cx, cy, cz = vertices[ic, 0] - px, vertices[ic, 1] - py, vertices[ic, 2] - pz
            la = math.sqrt(ax * ax + ay * ay + az * az)
            lb = math.sqrt(bx * bx + by * by + bz * bz)
            lc = math.sqrt(cx * cx + cy * cy + cz * cz)
            det = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
            den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc + (ax * cx + ay * cy + az * cz) * lb
                   + (bx * cx + by * cy + bz * cz) * la)
            w += math.atan2(det, den)
        out[i] = w / (2.0 * math.pi)
    return out


@njit(cache=True)
def _touching(points, clear, mesh, lz):
    """(P,) True where a triangle lies within clear[i] of point i (the triangle grid of `kernel_mesh`)."""
    out = np.zeros(points.shape[0], np.bool_)
    none = np.zeros(0, np.int64)
    for i in range(points.shape[0]):
        out[i] = _kernels._mesh_row(points[i, 0], points[i, 1], points[i, 2], clear[i], mesh, lz, none,
                                    np.int64(0), np.int64(0)) > 0
    return out


def clear_of_meshes(meshes, points, clear, period) -> np.ndarray:
    """(P,) True where a sphere of radius ``clear`` (P,) at each point (P, 3) m touches no mesh and lies
    in no closed one, the meshes at t = 0 (the packing's test; z periodic with ``period``, m, or None)."""
    points = np.ascontiguousarray(points, float).reshape(-1, 3)
    clear = np.ascontiguousarray(np.broadcast_to(clear, points.shape[:1]), float)
    if not meshes or not len(points):
        return np.ones(len(points), bool)
    lz = 1e30 if period is None else float(period)  # no image within reach
    ok = ~_touching(points, clear, kernel_mesh(meshes, 4 * float(clear.max())), lz)
    for m in meshes:
        if m.closed:
            inside = winding_number(points, np.asarray(m.vertices, float), np.asarray(m.triangles, np.int64)) > 0.5
            ok &= ~inside
    return ok
