"""Pre-charge: spheres, or clumps of the case's shape, inserted without overlap into the slot."""

from __future__ import annotations

import math

from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial.transform import Rotation

from tuyere.errors import CaseError
from tuyere.particles.mesh import case_meshes, clear_of_meshes
from tuyere.particles.shapes import case_template
from tuyere.particles.state import ParticleState
from tuyere.particles.system import slot_walls

if TYPE_CHECKING:
    from tuyere.case import Case


def fill_height(case: Case) -> float:
    """Top of the charge region, m (`tuyere.case.fill_height`)."""
    from tuyere.case import fill_height

    return fill_height(case)


def fill_bottom(case: Case) -> float:
    """Bottom of the charge region, m (`tuyere.case.fill_bottom`)."""
    from tuyere.case import fill_bottom

    return fill_bottom(case)


def _lattice(lz: float, spacing: float):
    """Cell sides (ax, ay, az) of a body-centred lattice whose sites are at
    least ``spacing`` apart, with az tiling the periodic thickness."""
    nz = max(1, int(lz // spacing))
    az = lz / nz
    ax = max(spacing, math.sqrt(max(0.0, (4 * spacing**2 - az**2) / 2)))
    return ax, ax, az


def _sites(case: Case, gap: float):
    """Body-centred lattice sites in the charge region, and the jitter
    half-width that keeps spheres at the sites apart and off the walls
    (and off the front and back walls with ``walls.front_back``, and the mesh walls)."""
    d, p = case.domain, case.particles
    rmax = p.radius_max
    ax, ay, az = _lattice(d.thickness, 2 * rmax * (1 + gap))
    nearest = min(ax, ay, az, 0.5 * math.sqrt(ax * ax + ay * ay + az * az))
    jit = (nearest - 2 * rmax) / (2 * math.sqrt(3))
    clear = rmax + math.sqrt(3) * jit * 1.0001
    top = fill_height(case)
    out = []
    for off in (0.0, 0.5):
        xs = np.arange(clear + off * ax, d.length - clear + 1e-12, ax)
        ys = np.arange(fill_bottom(case) + clear + off * ay, top - clear + 1e-12, ay)
        if case.walls.front_back:  # clear of the front and back walls too
            zs = np.arange(clear + off * az, d.thickness - clear + 1e-12, az)
        else:
            zs = (np.arange(int(round(d.thickness / az))) + off) * az
        g = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), -1).reshape(-1, 3)
        out.append(g)
    sites = np.concatenate(out)
    sites = sites[_tuyere_gap(case, sites) >= clear]
    meshes = case_meshes(case, "settle")  # the [[walls.mesh]] and a round tuyere's closed cylinder
    if meshes:
        sites = sites[clear_of_meshes(meshes, sites, clear, _period(case))]
    return sites, jit


def _period(case: Case):
    """The charge's z period, m (None with front and back walls)."""
    return None if case.walls.front_back else case.domain.thickness


def _charge(case: Case):
    """The spheres' centres at ``particles.count`` random lattice sites with their jitter (`pack`), and their
    radii."""
    p = case.particles
    for gap in (0.3, 0.2, 0.1, 0.05, 0.02):
        sites, jit = _sites(case, gap)
        if len(sites) >= p.count:
            break
    else:
        raise CaseError(f"particles.count: {p.count} spheres do not fit below settle.fill_height = "
                        f"{fill_height(case):g} m without overlaps (room for about {len(sites)}); "
                        "raise settle.fill_height or lower particles.count")
    rng = np.random.default_rng(p.seed)
    pos = sites[rng.choice(len(sites), p.count, replace=False)]
    pos += rng.uniform(-jit, jit, pos.shape)
    pos[:, 2] %= case.domain.thickness
    if p.diameter_min is not None and p.diameter_min < p.diameter_max:
        radius = rng.uniform(p.radius_min, p.radius_max, p.count)
    else:
        radius = np.full(p.count, p.radius_max)
    return pos, radius


#: candidates drawn per clump still to place in a round of `_random_clumps` (at least MIN_CANDIDATES), and
#: the rounds in a row that may take none before the region counts as full
CANDIDATES_PER_CLUMP, MIN_CANDIDATES, EMPTY_ROUNDS = 4, 20000, 10


def _sub_spheres(t, x, q, d):
    """(M, S, 3) sub-sphere centres and (M, S) radii of M clumps of template t at centres x (M, 3),
    orientations q (M, 4) and volume-equivalent diameters d (M,)."""
    rot = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()  # scipy: scalar last
    return x[:, None, :] + np.einsum("mij,sj->msi", rot, t.centres) * d[:, None, None], t.radii[None] * d[:, None]


def _tuyere_gap(case: Case, points):
    """(...) distance, m, from points (..., 3) to the protruding square tuyere's box (x up to the tip,
    y and z its side about the axis; z to the nearest periodic image); inf without one. A round tuyere
    is a closed mesh (`clear_of_meshes`)."""
    t, d = case.tuyere, case.domain
    if not (t.protrusion > 0 and t.shape == "square"):
        return np.full(points.shape[:-1], np.inf)
    lo = np.array([-np.inf, t.axis_height - t.side / 2, 0.5 * d.thickness - t.side / 2])
    hi = np.array([t.protrusion, t.axis_height + t.side / 2, 0.5 * d.thickness + t.side / 2])
    dz = points[..., 2] - 0.5 * d.thickness
    dz -= d.thickness * np.round(dz / d.thickness)
    q = points.copy()
    q[..., 2] = 0.5 * d.thickness + dz
    return np.linalg.norm(q - np.clip(q, lo, hi), axis=-1)


def _clear_of_walls(case: Case, c, r, meshes=()):
    """(M,) True where every sub-sphere (centres c (M, S, 3), radii r (M, S)) lies inside the charge region
    and clear of the walls, the tuyere and the ``meshes`` (`tuyere.particles.mesh.MeshWall`)."""
    dom = case.domain
    x, y, z = c[..., 0], c[..., 1], c[..., 2]
    ok = (x >= r) & (x <= dom.length - r) & (y >= fill_bottom(case) + r) & (y <= fill_height(case) - r)
    if case.walls.front_back:
        ok &= (z >= r) & (z <= dom.thickness - r)
    ok &= _tuyere_gap(case, c) >= r
    if meshes:
        ok &= clear_of_meshes(meshes, c.reshape(-1, 3), r.ravel(), _period(case)).reshape(r.shape)
    return ok.all(axis=1)


def _random_clumps(case: Case, t):
    """Random sequential addition of ``particles.count`` clumps of template t (`pack`): rounds of candidates
    at uniformly random centres in the charge region and uniformly random orientations (Shoemake's normalised
    4D Gaussian), each taken, in its round's order, when none of its sub-spheres overlaps one already taken,
    a wall or the tuyere; each clump's volume-equivalent diameter uniform in [d_min, d_max]. Returns centres
    (N, 3), orientations (N, 4) and diameters (N,). `CaseError` when the charge region cannot hold them
    (random addition jams near a solid fraction of 0.3: raise settle.fill_height, or domain.height with it)."""
    from scipy.spatial import cKDTree

    p, dom = case.particles, case.domain
    rng = np.random.default_rng(p.seed)
    n = p.count
    if p.diameter_min is not None and p.diameter_min < p.diameter_max:
        diameters = rng.uniform(p.diameter_min, p.diameter_max, n)
    else:
        diameters = np.full(n, 2 * p.radius_max)
    top = fill_height(case)
    periodic = not case.walls.front_back
    box = [3 * dom.length, 3 * top, dom.thickness] if periodic else None
    reach = 2 * float(t.radii.max()) * 2 * p.radius_max  # the largest sub-sphere diameter
    meshes = case_meshes(case, "settle")
    remaining = np.arange(n)
    pos, ori, dia = np.zeros((n, 3)), np.zeros((n, 4)), np.zeros(n)
    taken = np.zeros((0, 3))
    taken_r = np.zeros(0)
    placed, empty = 0, 0
    while empty < EMPTY_ROUNDS:
        m = max(CANDIDATES_PER_CLUMP * len(remaining), MIN_CANDIDATES)
        x = rng.uniform([0.0, fill_bottom(case), 0.0], [dom.length, top, dom.thickness], (m, 3))
        q = rng.normal(size=(m, 4))
        q /= np.linalg.norm(q, axis=1)[:, None]
        idx = remaining[np.arange(m) % len(remaining)]
        c, r = _sub_spheres(t, x, q, diameters[idx])
        if periodic:
            c[..., 2] %= dom.thickness
        inside = np.flatnonzero(_clear_of_walls(case, c, r, meshes))  # in the charge region, clear of the walls
        x, q, idx, c, r = x[inside], q[inside], idx[inside], c[inside], r[inside]
        m = len(inside)
        ok = np.ones(m, bool)
        flat, flat_r = c.reshape(-1, 3), r.ravel()
        owner = np.repeat(np.arange(m), t.count)
        tree = cKDTree(flat, boxsize=box)
        if len(taken):  # overlaps with the clumps already taken
            hit = cKDTree(taken, boxsize=box).sparse_distance_matrix(tree, reach, output_type="ndarray")
            hit = hit[hit["v"] < taken_r[hit["i"]] + flat_r[hit["j"]]]
            ok[owner[hit["j"]]] = False
        pairs = tree.query_pairs(reach, output_type="ndarray")  # overlaps within the round
        pairs = pairs[owner[pairs[:, 0]] != owner[pairs[:, 1]]]
        gap = flat[pairs[:, 0]] - flat[pairs[:, 1]]
        if periodic:
            gap[:, 2] -= dom.thickness * np.round(gap[:, 2] / dom.thickness)
        pairs = pairs[np.einsum("ij,ij->i", gap, gap) < (flat_r[pairs[:, 0]] + flat_r[pairs[:, 1]]) ** 2]
        lo, hi = np.minimum(owner[pairs[:, 0]], owner[pairs[:, 1]]), np.maximum(owner[pairs[:, 0]], owner[pairs[:, 1]])
        conflicts = {}
        for a, b in zip(lo.tolist(), hi.tolist()):
            conflicts.setdefault(b, set()).add(a)
        accepted, chosen, used = [], set(), set()
        for k in np.flatnonzero(ok).tolist():
            if idx[k] in used or (k in conflicts and conflicts[k] & chosen):
                continue
            accepted.append(k)
            chosen.add(k)
            used.add(idx[k])
        empty = 0 if accepted else empty + 1
        if not accepted:
            continue
        a = np.array(accepted)
        sl = slice(placed, placed + len(a))
        pos[sl], ori[sl], dia[sl] = x[a], q[a], diameters[idx[a]]
        placed += len(a)
        taken = np.concatenate([taken, c[a].reshape(-1, 3)])
        taken_r = np.concatenate([taken_r, r[a].ravel()])
        remaining = np.setdiff1d(remaining, idx[a])
        if placed == n:
            order = np.argsort(pos[:, 1], kind="stable")  # bottom first: bodies in height order
            return pos[order], ori[order], dia[order]
    raise CaseError(f"particles.count: {n} {p.shape} clumps do not fit below settle.fill_height = {top:g} m "
                    f"without overlaps (random addition placed {placed}); raise settle.fill_height (and "
                    "domain.height with it for the settle) or lower particles.count")


def pack(case: Case) -> ParticleState:
    """``case.particles.count`` particles at rest, without overlaps, in the slot
    between the floor and ``settle.fill_height``, clear of the walls, the
    tuyere and the mesh walls (none inside a closed one).

    Spheres sit at randomly chosen sites of a body-centred lattice (site
    spacing 2 R_max (1 + g), g the largest of 0.3, 0.2, 0.1, 0.05, 0.02 that
    gives enough sites), each displaced by a uniform random jitter that
    cannot make two touch; radii uniform in [d_min/2, d_max/2] when the case
    is polydisperse. Clumps (``particles.shape``, `shapes`) are added at
    random (`_random_clumps`). Seeded by ``particles.seed``
    (`numpy.random.default_rng`).

    Raises
    ------
    CaseError
        The charge region cannot hold that many particles.
    """
    p = case.particles
    if p.shape == "sphere":
        pos, radius = _charge(case)
        return ParticleState.create(pos, radius, p.density, n_walls=len(slot_walls(case)))
    t = case_template(case)
    pos, q, d = _random_clumps(case, t)
    s = t.count
    return ParticleState.create_clumps(
        pos, q, offset=(t.centres[None] * d[:, None, None]).reshape(-1, 3), radius=(t.radii[None] * d[:, None]).ravel(),
        share=(t.sub_volumes[None] * d[:, None] ** 3).ravel(), start=np.arange(p.count + 1) * s,
        inertia=t.principal_inertia[None] * d[:, None] ** 5, density=p.density, n_walls=len(slot_walls(case)))
