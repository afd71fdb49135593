"""Clump templates: rigid bodies of overlapping spheres, and their mass properties.

`template` builds a registered template (`tuyere.models.SHAPES`) for a volume-equivalent
diameter of 1, in its principal frame: the sub-spheres, and the volume, centre, inertia,
power-diagram sub-volumes, surface area, sphericity and extent of their union, with
overlaps counted once. `Template.scaled` gives the same at another diameter.

The union's integrals, each with a bound:

- z is cut into N slabs of thickness h. A plane z meets the union U in a union of discs; in
  the plane everything is exact: the arcs of each circle that no other disc covers, the plane
  moments F_f(z) = int_{U(z)} f dA for f in (1, x, y, x^2, xy, y^2) by Green's theorem along
  those arcs, and their derivatives (the boundary moves with the radii rho_k(z):
  dF_f/dz = -sum_k (z - z_k) G_k,f(z), G_k,f the integral of f over circle k's exposed
  arcs in their angle).
- A 3D moment int_U f z^m dV is summed over the slabs by the midpoint rule with its slope
  term, F_f(z_c) int z^m dz + F_f'(z_c) int z^m (z - z_c) dz.
- The bound: over a slab, the covered half-angles, the radii and so each G_k,f lie in
  intervals (the half-angle arccos((d^2 + w_k - w_j) / (2 d rho_k)) has a numerator linear
  in z, w = rho^2), which bracket dF_f/dz in [F'_lo, F'_hi]. Since
  F(z) - F(z_c) - F'(z_c)(z - z_c) is at most (F'_hi - F'_lo)|z - z_c|, the slab's error is
  at most (F'_hi - F'_lo) max|z|^m h^2 / 4: rigorous, in exact arithmetic (round-off, about
  1e-15 relative, is below it), and of second order in h. The surface area
  sum_k r_k int theta_k dz (Archimedes: a sphere's zone has area r dphi dz; theta_k the
  exposed angle of circle k) has the first-order bound sum r_k h (theta_hi - theta_lo).
- The centre X = M1 / V and the inertia I = (tr M2) 1 - M2 - (|M1|^2 1 - M1 M1^T) / V
  (per unit density, about X) carry the moments' bounds through interval arithmetic; the
  principal moments, eigenvalues of I, are each within the Frobenius norm of the bound on I
  (Weyl), and so is the tensor's departure from diagonal in the principal frame.
- N starts at 512 and grows until the relative bounds on the volume and the principal
  moments are below ``tolerance`` and on the surface area below `AREA_TOLERANCE`.

The sub-volumes split the union by the power (Laguerre) diagram of the spheres: each point of
U to the sphere k of least power |x - c_k|^2 - r_k^2, which holds it (Edelsbrunner, Discrete
Comput. Geom. 13 (1995) 415); in a plane that is the power diagram of the discs, and each
disc's share is clipped and measured exactly. They are summed by the same midpoint rule as the
volume, so they sum to it.

>>> t = template("dimer", aspect=1.5)
>>> t.centres.round(4).tolist(), t.radii.round(4).tolist()
([[-0.21, 0.0, 0.0], [0.21, 0.0, 0.0]], [0.42, 0.42])
>>> round(t.volume, 6), round(t.aspect, 6), round(t.sphericity, 3)
(0.523599, 1.5, 0.945)
>>> t.scaled(0.004).radii.round(6).tolist()
[0.00168, 0.00168]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from tuyere.errors import CaseError
from tuyere.models import SHAPES, custom_spheres
from tuyere.particles import _shape_kernels

#: relative bound on the surface area (and so the sphericity) that the integration refines to
AREA_TOLERANCE = 1e-3
#: slabs of the first pass, and the most the refinement may take
FIRST_SLABS, MAX_SLABS = 512, 1 << 20
#: centre distance of the tetrahedron's spheres, in sphere radii (each pair overlaps by half a radius)
TETRAHEDRON_EDGE = 1.5


@dataclass(frozen=True, eq=False)
class Template:
    """A clump of S sub-spheres and the mass properties of their union (overlaps counted once).

    Lengths are m at ``diameter`` (the volume-equivalent diameter: ``volume`` = pi/6 diameter^3),
    in the principal frame: the centre of mass at the origin, the inertia tensor diagonal,
    ``principal_inertia`` ascending (to within its bound). Each ``*_error`` is a rigorous bound on the difference
    between the quantity and the true one of these spheres (see the module docstring).

    Attributes
    ----------
    name : str
        The template's name in `tuyere.models.SHAPES`.
    centres : ndarray of shape (S, 3)
        The sub-spheres' centres, m.
    radii : ndarray of shape (S,)
        Their radii, m.
    diameter : float
        The volume-equivalent diameter d, m.
    volume : float
        pi/6 d^3, m^3; the union's true volume is within ``volume_error`` of it.
    principal_inertia : ndarray of shape (3,)
        The principal moments of inertia per unit density, m^5 (times the density: kg m^2).
    sub_volumes : ndarray of shape (S,)
        The union's volume split among the sub-spheres by their power diagram, m^3 (sums to
        ``volume``; a buried sphere gets 0).
    surface_area : float
        The union's surface area, m^2.
    sphericity : float
        Wadell's sphericity pi d^2 / surface_area (Wadell, J. Geol. 43 (1935) 250).
    aspect : float
        The longest over the shortest extent of the union along the principal axes.
    bounding_radius : float
        max_k |c_k| + r_k, m: every point of the body lies within it of the centre of mass.
    volume_error, centre_error, inertia_error, surface_area_error, sphericity_error : float
        The bounds: m^3, m (the true centre of mass lies within it of the origin), m^5 (each
        principal moment, and the Frobenius norm of the true tensor's difference from
        diag(principal_inertia)), m^2, and 1.
    slabs : int
        The slabs the integration took (0: one sphere, in closed form).
    """

    name: str
    centres: np.ndarray
    radii: np.ndarray
    diameter: float
    volume: float
    principal_inertia: np.ndarray
    sub_volumes: np.ndarray
    surface_area: float
    sphericity: float
    aspect: float
    bounding_radius: float
    volume_error: float
    centre_error: float
    inertia_error: float
    surface_area_error: float
    sphericity_error: float
    slabs: int

    @property
    def count(self) -> int:
        """S, the number of sub-spheres."""
        return len(self.radii)

    def scaled(self, diameter: float) -> Template:
        """The same template at volume-equivalent diameter ``diameter`` (m): lengths scale as d,
        volumes as d^3, inertia as d^5."""
        if not (math.isfinite(diameter) and diameter > 0):
            raise ValueError(f"a positive finite diameter expected, got {diameter!r}")
        s = diameter / self.diameter
        return replace(self, centres=_frozen(self.centres * s), radii=_frozen(self.radii * s), diameter=diameter,
                       volume=math.pi / 6 * diameter**3, principal_inertia=_frozen(self.principal_inertia * s**5),
                       sub_volumes=_frozen(self.sub_volumes * s**3), surface_area=self.surface_area * s**2,
                       bounding_radius=self.bounding_radius * s, volume_error=self.volume_error * s**3,
                       centre_error=self.centre_error * s, inertia_error=self.inertia_error * s**5,
                       surface_area_error=self.surface_area_error * s**2)


def template(name: str, *, aspect: float | None = None, spheres=None, tolerance: float = 1e-6) -> Template:
    """The template ``name`` of `tuyere.models.SHAPES` at a volume-equivalent diameter of 1.

    Parameters
    ----------
    name : str
        A registered template.
    aspect : float, optional
        Its aspect (the longest over the shortest extent), within the registry's range; the
        registry's default where None. Only for templates that have one.
    spheres : sequence of [x, y, z, r], optional
        The custom template's spheres, any scale (scaled to the diameter); only for "custom".
    tolerance : float
        Relative bound on the volume and the principal moments to refine to.

    Raises
    ------
    ValueError
        An unknown name, an aspect out of range or given to a template without one, spheres
        given to a named template, or custom spheres that are missing, have r <= 0 or do not
        overlap into one body.
    """
    if name not in SHAPES:
        raise ValueError(f"unknown shape {name!r}: one of {', '.join(SHAPES.names)} expected")
    aspect = SHAPES[name].checked_aspect(name, aspect)
    if name == "custom":
        rows = tuple(map(tuple, custom_spheres(spheres)))
    elif spheres is not None:
        raise ValueError(f"spheres are for the custom template only, not {name!r}")
    else:
        rows = None
    if not 0 < tolerance < 1:
        raise ValueError(f"a tolerance in (0, 1) expected, got {tolerance!r}")
    return _template(name, aspect, rows, float(tolerance))


# ---------------------------------------------------------------- the templates' spheres (radius 1 scale)

def _sphere(aspect):
    return [[0.0, 0.0, 0.0]], [1.0]


def _dimer(aspect):
    """Centres +-(A - 1) on x: length 2 A, width 2."""
    a = aspect - 1.0
    return [[-a, 0.0, 0.0], [a, 0.0, 0.0]], [1.0, 1.0]


def _trimer(aspect):
    """Centres 0 and +-(A - 1) on x: length 2 A, width 2."""
    a = aspect - 1.0
    return [[-a, 0.0, 0.0], [0.0, 0.0, 0.0], [a, 0.0, 0.0]], [1.0, 1.0, 1.0]


def _tetrahedron(aspect):
    """Centres on alternate corners of a cube, `TETRAHEDRON_EDGE` apart."""
    a = TETRAHEDRON_EDGE / (2.0 * math.sqrt(2.0))
    return [[a, a, a], [a, -a, -a], [-a, a, -a], [-a, -a, a]], [1.0] * 4


def _ring(n, radius, rho):
    return [[rho * math.cos(2 * math.pi * k / n), rho * math.sin(2 * math.pi * k / n), 0.0] for k in range(n)], \
        [radius] * n


def _pellet(aspect):
    """A central sphere and six equal ones on a ring of radius A - 1 in the xy plane: diameter
    2 A, thickness 2; the spheres of a cylinder of thickness 2 and diameter 2 A touching its faces and rim."""
    centres, radii = _ring(6, 1.0, aspect - 1.0)
    return [[0.0, 0.0, 0.0], *centres], [1.0, *radii]


def _lentil(aspect):
    """A central sphere of radius 1 and eight of radius 1/2 on a ring of radius A - 1/2: diameter
    2 A, thickness 2 in the middle, 1 at the rim; the spheres touch both faces of the lens with
    caps of radius (A - 1/2)^2 + 3/4."""
    centres, radii = _ring(8, 0.5, aspect - 0.5)
    return [[0.0, 0.0, 0.0], *centres], [1.0, *radii]


TEMPLATES = SHAPES.fill({"sphere": _sphere, "dimer": _dimer, "trimer": _trimer, "tetrahedron": _tetrahedron,
                         "pellet": _pellet, "lentil": _lentil, "custom": None})


# ---------------------------------------------------------------- mass properties

def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


@lru_cache(maxsize=64)
def _template(name, aspect, rows, tolerance) -> Template:
    if rows is not None:
        a = np.array(rows)
        centres, radii = a[:, :3], a[:, 3]
    else:
        centres, radii = (np.array(v, dtype=float) for v in TEMPLATES[name](aspect))
    if len(radii) == 1:
        return _one_sphere(name)
    return _union(name, centres, radii, tolerance)


def _one_sphere(name) -> Template:
    """A sphere, in closed form: V = pi/6, I = (2/5) V r^2, area pi (d = 1)."""
    r = 0.5
    return Template(name, _frozen([[0.0, 0.0, 0.0]]), _frozen([r]), 1.0, math.pi / 6,
                    _frozen([0.4 * math.pi / 6 * r * r] * 3), _frozen([math.pi / 6]), math.pi, 1.0, 1.0, r,
                    0.0, 0.0, 0.0, 0.0, 0.0, 0)


def _integrate(centres, radii, tolerance):
    """The slab integrals, refined until the bounds meet the tolerances (see the module docstring)."""
    n = FIRST_SLABS
    while True:
        est, err, area, area_err, sub = _shape_kernels.slab_integrals(centres, radii, n)
        moments = _Moments(est, err)
        inertia, inertia_err = moments.inertia()
        rel = max(err[0] / est[0], inertia_err / np.linalg.eigvalsh(inertia)[0])
        # the moments' bound falls as n^-2, the area's as n^-1
        need = max(n * math.sqrt(rel / tolerance), n * (area_err / area) / AREA_TOLERANCE)
        if need <= n or n >= MAX_SLABS:
            return moments, inertia, inertia_err, area, area_err, sub, n
        n = min(MAX_SLABS, int(1.1 * need) + 1)


def _union(name, centres, radii, tolerance) -> Template:
    moments, inertia, inertia_err, area, area_err, sub, n = _integrate(centres, radii, tolerance)
    centre, centre_err = moments.centre()
    if np.linalg.norm(centre) <= centre_err:
        # a template's centre of symmetry: the origin is within the bound of the centre anyway
        centre, centre_err = np.zeros(3), centre_err + float(np.linalg.norm(centre))
    rotation = _principal_axes(inertia, inertia_err)
    principal = np.diag(rotation.T @ inertia @ rotation).copy()
    c = (centres - centre) @ rotation
    # to the volume-equivalent diameter 1
    volume, volume_err = moments.v
    s = (math.pi / 6 / volume) ** (1 / 3)
    c, r = c * s, radii * s
    lo, hi = np.min(c - r[:, None], axis=0), np.max(c + r[:, None], axis=0)
    extent = hi - lo
    sphericity, sphericity_err = _sphericity(volume, volume_err, area, area_err)
    return Template(
        name, _frozen(c), _frozen(r), 1.0, math.pi / 6, _frozen(principal * s**5), _frozen(sub * s**3),
        float(area * s**2), float(sphericity), float(extent.max() / extent.min()),
        float(np.max(np.linalg.norm(c, axis=1) + r)), float(volume_err * s**3), float(centre_err * s),
        float(inertia_err * s**5), float(area_err * s**2), float(sphericity_err), n)


def _principal_axes(inertia, bound) -> np.ndarray:
    """A proper rotation whose columns are principal axes, the moments ascending. A tensor diagonal
    within its bound (a template built in its frame of symmetry) keeps its axes, ordered, and
    moments equal within twice the bound keep their order: a degenerate pair (a dimer, a ring) or
    triple (the tetrahedron) is not turned by the integration's error."""
    off = inertia - np.diag(np.diag(inertia))
    if np.max(np.abs(off)) <= bound:
        d, order = np.diag(inertia), [0, 1, 2]
        for _ in range(2):  # a bubble sort that swaps only moments more than 2 bounds apart
            for i in range(2):
                if d[order[i]] > d[order[i + 1]] + 2 * bound:
                    order[i], order[i + 1] = order[i + 1], order[i]
        rotation = np.eye(3)[:, order]
    else:
        rotation = np.linalg.eigh(inertia)[1]
    if np.linalg.det(rotation) < 0:
        rotation[:, 2] *= -1
    return rotation


def _sphericity(volume, volume_err, area, area_err):
    """pi^(1/3) (6 V)^(2/3) / A and the bound from V and A's."""
    psi = lambda v, a: math.pi ** (1 / 3) * (6 * v) ** (2 / 3) / a
    value = psi(volume, area)
    lo, hi = psi(volume - volume_err, area + area_err), psi(volume + volume_err, area - area_err)
    return value, max(hi - value, value - lo)


class _Moments:
    """The ten moments (V, M1, M2 of `_shape_kernels`) as intervals [estimate - bound, estimate + bound],
    and the centre and inertia they give (interval arithmetic)."""

    def __init__(self, est, err):
        iv = lambda i: (est[i], err[i])
        self.v = iv(0)
        self.m1 = [iv(1), iv(2), iv(3)]
        # M2 as a symmetric 3x3 of intervals: xx yy zz xy xz yz = 4 5 6 7 8 9
        index = {(0, 0): 4, (1, 1): 5, (2, 2): 6, (0, 1): 7, (0, 2): 8, (1, 2): 9}
        self.m2 = [[iv(index[min(i, j), max(i, j)]) for j in range(3)] for i in range(3)]

    def centre(self):
        """X = M1 / V and the radius of the ball around it that holds the true centre."""
        x = [_div(m, self.v) for m in self.m1]
        return np.array([c for c, _ in x]), math.sqrt(sum(e * e for _, e in x))

    def inertia(self):
        """I = (tr M2) 1 - M2 - (|M1|^2 1 - M1 M1^T) / V about the centre, per unit density, and the
        Frobenius norm of the bound on its entries."""
        out, bound = np.zeros((3, 3)), np.zeros((3, 3))
        for i in range(3):
            for j in range(3):
                if i == j:
                    others = [k for k in range(3) if k != i]
                    j_ = _add(self.m2[others[0]][others[0]], self.m2[others[1]][others[1]])
                    c_ = _div(_add(_sq(self.m1[others[0]]), _sq(self.m1[others[1]])), self.v)
                else:
                    j_ = _neg(self.m2[i][j])
                    c_ = _neg(_div(_mul(self.m1[i], self.m1[j]), self.v))
                out[i, j], bound[i, j] = _add(j_, _neg(c_))
        return out, float(np.linalg.norm(bound))


# intervals as (midpoint, radius): exact in the midpoint, rigorous in the radius
def _add(a, b):
    return a[0] + b[0], a[1] + b[1]


def _neg(a):
    return -a[0], a[1]


def _ends(a):
    return a[0] - a[1], a[0] + a[1]


def _from_ends(value, lo, hi):
    """The interval about ``value`` that holds [lo, hi]."""
    return value, max(hi - value, value - lo, 0.0)


def _mul(a, b):
    ends = [p * q for p in _ends(a) for q in _ends(b)]
    return _from_ends(a[0] * b[0], min(ends), max(ends))


def _sq(a):
    lo, hi = _ends(a)
    top = max(lo * lo, hi * hi)
    return _from_ends(a[0] * a[0], 0.0 if lo <= 0.0 <= hi else min(lo * lo, hi * hi), top)


def _div(a, b):
    lo, hi = _ends(b)
    if lo <= 0.0:
        raise ValueError("the volume's bound reaches zero: refine the integration")
    ends = [p / q for p in _ends(a) for q in (lo, hi)]
    return _from_ends(a[0] / b[0], min(ends), max(ends))


def case_template(case) -> Template:
    """The template of a case's particles (``particles.shape``, ``aspect``, ``spheres``) at a
    volume-equivalent diameter of 1 (computed once per template)."""
    p = case.particles
    rows = None if p.spheres is None else [list(map(float, row)) for row in p.spheres]
    return template(p.shape, aspect=p.aspect, spheres=rows)


def sub_sphere_radius_max(case) -> float:
    """The largest sphere radius of a case's bed, m: its spheres', or its clumps' largest sub-sphere's
    (what the neighbour search's cells must hold)."""
    p = case.particles
    if p.shape == "sphere":
        return p.radius_max
    return float(np.max(case_template(case).radii)) * 2 * p.radius_max


def check_particles(case, *, force: bool = False) -> list[str]:
    """Checks of a case's clumps that need their template (`tuyere.case.check_case` has the rest): they fit
    the slot (`DEMSystem.from_case`) and the inlet box of ``flow.feed``, and the DEM steps are within the
    Rayleigh step of the smallest sub-sphere. Returns warnings; raises `CaseError` (the step only unless
    ``force``)."""
    from tuyere.case import MAX_RAYLEIGH_FRACTION, rayleigh_time_step
    from tuyere.particles.system import DEMSystem

    p = case.particles
    DEMSystem.from_case(case, case.dem.step)
    if p.shape == "sphere":
        return []
    feed = case.flow.feed if case.flow is not None else None
    span = 2 * case_template(case).bounding_radius * 2 * p.radius_max
    if feed is not None and min(b - a for a, b in zip(feed.lo, feed.hi)) < span:
        raise CaseError(f"flow.feed: the box {list(feed.lo)}..{list(feed.hi)} m cannot hold one {p.shape} clump "
                        f"(its bounding sphere {span:g} m across at particles.diameter_max; each side at least "
                        "that expected)")
    warnings = []
    r_min = float(np.min(case_template(case).radii)) * 2 * p.radius_min
    dt_r = rayleigh_time_step(r_min, p.density, p.shear_modulus, p.poisson_ratio)
    for key in ("step", "settle_step"):
        dt = getattr(case.dem, key)
        if dt / dt_r > MAX_RAYLEIGH_FRACTION:
            msg = (f"dem.{key}: {dt:g} s is {dt / dt_r:.0%} of the Rayleigh step {dt_r:.3g} s of the smallest "
                   f"sub-sphere of the {p.shape} clumps ({r_min:.3g} m); at most {MAX_RAYLEIGH_FRACTION:.0%} "
                   f"({MAX_RAYLEIGH_FRACTION * dt_r:.3g} s) expected")
            if not force:
                raise CaseError(msg + " (--force to run anyway)")
            warnings.append(msg)
    return warnings
