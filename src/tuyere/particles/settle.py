"""Settling the charge under gravity, and the figures of a settled bed."""

from __future__ import annotations

import math
import time

import numpy as np
from typing import TYPE_CHECKING

from scipy.integrate import quad

from tuyere.particles.packing import pack
from tuyere.particles.state import ParticleState, kinetic_energy
from tuyere.particles.system import DEMSystem

if TYPE_CHECKING:
    from tuyere.case import Case


def fill_case(case: Case) -> Case | None:
    """The case the charge first settles in: ``settle.fill_friction`` (sliding,
    particle and wall) and ``settle.fill_rolling_friction`` in place of the
    contact section's; None when neither is set."""
    s = case.settle
    update = {}
    if s.fill_friction is not None:
        update.update(friction_particle=s.fill_friction, friction_wall=s.fill_friction)
    if s.fill_rolling_friction is not None:
        update.update(rolling_friction=s.fill_rolling_friction, rolling_friction_wall=s.fill_rolling_friction)
    if not update:
        return None
    return case.model_copy(update={"contact": case.contact.model_copy(update=update)})


def settle(case: Case, state: ParticleState | None = None, *, progress=None, callback=None, dt: float | None = None):
    """Settle a charge under gravity until it comes to rest.

    Steps at ``dem.settle_step`` (or ``dt``) in chunks of
    ``settle.check_interval`` of simulated time; after each chunk the mean
    kinetic energy per particle, (sum 1/2 m v^2 + 1/2 I w^2)/N, is compared
    with ``settle.kinetic_energy_threshold``. Gives up when ``state.time``
    reaches ``settle.max_time``.

    When `fill_case` gives a fill case, the charge settles in it first and
    then, with the case's own friction, again until at rest. Frictions lower
    than the material's while the charge falls give a denser bed; the
    material's friction then holds it. A state given with time > 0 and a
    kinetic energy below the threshold (a checkpoint after the first stage)
    goes straight to the second.

    Parameters
    ----------
    case : Case
    state : ParticleState, optional
        A charge or a checkpointed state to continue; default `pack(case)`.
    progress : object with ``update(t, steps)``, optional
        E.g. `tuyere.progress.SimProgress`; called after each chunk.
    callback : callable(state), optional
        Called after each chunk (e.g. to checkpoint); may raise to stop.
    dt : float, optional
        Step, s; default ``case.dem.settle_step``.

    Returns
    -------
    state : ParticleState
    info : dict
        ``settled`` (bool), ``settle_sim_time_s`` (state.time), ``steps``
        (state.step), ``final_kinetic_energy_per_particle_J``,
        ``wall_time_s`` (this call), ``dt_s`` and ``kinetic_energy_history``
        ([t, KE per particle] after each chunk of this call).
    """
    dt = case.dem.settle_step if dt is None else dt
    state = pack(case) if state is None else state
    wall0 = time.perf_counter()
    history = []
    fill = fill_case(case)
    first_done = state.time > 0 and kinetic_energy(state) / state.n_bodies < case.settle.kinetic_energy_threshold
    settled = True
    if fill is not None and not first_done:
        settled = _settle_stage(fill, state, dt, history, progress, callback)
    if settled:
        settled = _settle_stage(case, state, dt, history, progress, callback)
    return state, {
        "settled": settled,
        "settle_sim_time_s": state.time,
        "steps": state.step,
        "final_kinetic_energy_per_particle_J": kinetic_energy(state) / state.n_bodies,
        "wall_time_s": time.perf_counter() - wall0,
        "dt_s": dt,
        "kinetic_energy_history": history,
    }


def _settle_stage(case: Case, state: ParticleState, dt: float, history: list, progress, callback) -> bool:
    """Step ``state`` with the contact law of ``case`` until its KE per particle
    is below the threshold (True) or ``settle.max_time`` is reached (False)."""
    system = DEMSystem.from_case(case, dt)
    s = case.settle
    chunk = max(1, round(s.check_interval / dt))
    while state.time < s.max_time - 0.5 * dt:
        n = min(chunk, max(1, round((s.max_time - state.time) / dt)))
        system.step(state, n)
        ke = kinetic_energy(state) / state.n_bodies
        history.append([state.time, ke])
        if progress is not None:
            progress.update(state.time, n)
        if callback is not None:
            callback(state)
        if ke < s.kinetic_energy_threshold:
            return True
    return False


# ----------------------------------------------------------------- bed figures

def _below(y, c, r):
    """Volume of spheres (centres c, radii r) below the plane at y."""
    t = np.clip(y - c, -r, r)
    return math.pi * (r + t) ** 2 * (2 * r - t) / 3


def _strip_area(u0, u1, rho):
    """Area of a disc of radius rho (centred at 0) between u = u0 and u1."""
    if rho <= 0:
        return 0.0
    f = lambda u: (lambda s: s * math.sqrt(rho * rho - s * s) + rho * rho * math.asin(s / rho))(min(max(u, -rho), rho))
    return f(u1) - f(u0)


def _volume_in_box(c, r, x0, x1, y0, y1, w=None):
    """Exact volume of the spheres inside x0 < x < x1, y0 < y < y1 (all z),
    each counted w times (default once).

    Spheres cut by planes of one axis only: cap formulas; cut by an x and a
    y plane: integral over y of the disc-strip area (scipy quad, 1e-12).
    """
    total = lambda a, v: float(np.sum(v if w is None else w[a] * v))
    cx, cy = c[:, 0], c[:, 1]
    inx = (cx - r >= x0) & (cx + r <= x1)
    iny = (cy - r >= y0) & (cy + r <= y1)
    outx = (cx + r <= x0) | (cx - r >= x1)
    outy = (cy + r <= y0) | (cy - r >= y1)
    keep = ~(outx | outy)
    vol = 0.0
    a = keep & inx & iny
    vol += total(a, 4 / 3 * math.pi * r[a] ** 3)
    a = keep & inx & ~iny
    vol += total(a, _below(y1, cy[a], r[a]) - _below(y0, cy[a], r[a]))
    a = keep & iny & ~inx
    vol += total(a, _below(x1, cx[a], r[a]) - _below(x0, cx[a], r[a]))
    for i in np.flatnonzero(keep & ~inx & ~iny):
        lo, hi = max(y0, cy[i] - r[i]), min(y1, cy[i] + r[i])
        g = lambda y: _strip_area(x0 - cx[i], x1 - cx[i], math.sqrt(max(r[i] ** 2 - (y - cy[i]) ** 2, 0.0)))  # noqa: B023 - quad calls g in this iteration only
        # the integrand has kinks where the disc's edge crosses a plane x = x0, x1
        kinks = [cy[i] + sgn * math.sqrt(r[i] ** 2 - (x - cx[i]) ** 2)
                 for x in (x0, x1) if abs(x - cx[i]) < r[i] for sgn in (-1, 1)]
        kinks = [y for y in kinks if lo < y < hi]
        vol += (1.0 if w is None else w[i]) * quad(g, lo, hi, points=kinks or None, epsabs=1e-16, epsrel=1e-10,
                                                 limit=200)[0]
    return vol


def _clump_weights(state: ParticleState):
    """(N,) the factor each sub-sphere's volume counts with (its share of the clump over 4/3 pi R^3: a clump's
    overlaps counted once, spread over its sub-spheres), or None for spheres."""
    if state.bodies is None:
        return None
    return state.solid_volume() / (4.0 / 3.0 * math.pi * state.radius**3)


def solid_fraction_profile(state: ParticleState, case: Case, dy: float):
    """Horizontally averaged solid fraction in slabs of thickness dy over the
    whole slot (exact sphere-slab volumes; a clump's sub-spheres each weighted
    by its share of the clump's volume). Returns (slab centres, phi)."""
    c, r, w = state.position, state.radius, _clump_weights(state)
    top = float(np.max(c[:, 1] + r))
    edges = np.arange(0.0, top + dy, dy)
    if w is None:
        below = np.array([np.sum(_below(e, c[:, 1], r)) for e in edges])
    else:
        below = np.array([np.sum(w * _below(e, c[:, 1], r)) for e in edges])
    area = case.domain.length * case.domain.thickness
    return 0.5 * (edges[1:] + edges[:-1]), np.diff(below) / (area * dy)


def bed_statistics(state: ParticleState, case: Case) -> dict:
    """Figures of a (settled) bed.

    bed_height_m
        The height of the surface: the highest y at which the horizontally
        averaged solid fraction (slabs of d/4 over the whole slot) falls to
        half of its mean over the bulk's height range (below), linearly
        interpolated between slab centres.
    solid_fraction_bulk
        Exact sphere volume inside a box / box volume; the box spans
        x in [2d, length - 2d], the whole (periodic) thickness, and y from
        2d above the floor (``settle.fill_bottom`` above the slot's: a bin's
        plate) and the tuyere's top to 2d below the level under which 99 %
        of the particle volume lies (d the mean diameter).
    mean_coordination
        Particle-particle contacts (overlap > 0) per particle, 2 N_c / N (of
        clumps: the clumps each touches, however many sub-spheres touch).
    particles
        N (spheres or clumps).

    A clump's volume is its sub-spheres' each weighted by its share of the
    clump (`ParticleState.solid_volume`), and d its volume-equivalent diameter.
    """
    c, r = state.position, state.radius
    vol = state.solid_volume()
    d = 2 * float(np.mean(state.radius)) if state.bodies is None else float(np.mean(np.cbrt(6 / math.pi * state.bodies.volume)))
    order = np.argsort(c[:, 1])
    h99 = float(c[order, 1][np.searchsorted(np.cumsum(vol[order]), 0.99 * vol.sum())])
    t = case.tuyere
    base = case.settle.fill_bottom  # a floor raised off the slot's (a bin's plate)
    y0 = base + 2 * d + (t.axis_height + t.outer / 2 if t.protrusion > 0 else 0.0)
    y1 = h99 - 2 * d
    x0, x1 = 2 * d, case.domain.length - 2 * d
    if y1 <= y0 or x1 <= x0:
        y0, y1 = base + 2 * d, max(h99 - 2 * d, base + 3 * d)
    box = (x1 - x0) * (y1 - y0) * case.domain.thickness
    phi_bulk = _volume_in_box(c, r, x0, x1, y0, y1, _clump_weights(state)) / box
    yc, phi = solid_fraction_profile(state, case, d / 4)
    inside = (yc > y0) & (yc < y1)
    half = 0.5 * (float(np.mean(phi[inside])) if inside.any() else phi_bulk)
    k = int(np.flatnonzero(phi >= half)[-1])
    height = float(yc[k])
    if k + 1 < len(phi):
        height += (phi[k] - half) / (phi[k] - phi[k + 1]) * (yc[k + 1] - yc[k])
    system = DEMSystem.from_case(case, case.dem.step)
    s = state if state.list_built else state.copy()
    z = system.contacts_per_particle(s)
    return {
        "particles": state.n_bodies,
        "bed_height_m": float(height),
        "solid_fraction_bulk": phi_bulk,
        "mean_coordination": float(z.mean()),
    }
