"""Particles in and out: a bed that drains through a discharge and is fed at the top (the case's ``[flow]``).

At each flow event (every ``flow.every`` coupling steps of the blast, between two kernel runs):

1. the discharge removes every sphere whose centre lies in its region (`tuyere.case.Discharge.contains`;
   z taken in the periodic slot), or every clump whose centre of mass does, whole;
2. the feed adds spheres at rest in its box, drawn from the case's size distribution (uniform radius in
   [d_min/2, d_max/2], or d/2) of the case's material, each placed by random sequential addition: a
   centre uniform in the box shrunk by its radius, taken when it overlaps no sphere (the periodic z
   minimum image), no wall and no sphere placed before it, else drawn again, up to `ATTEMPTS` times (the
   box is then full: the event feeds no more). A clump's volume-equivalent diameter is drawn as a sphere's,
   its orientation uniformly (a normalised 4D Gaussian), its centre of mass in the box shrunk by its
   bounding radius, and it is taken when none of its sub-spheres overlaps. What is fed:

   - ``rate`` R kg/s: the mass due accumulates, D += R (t - t_last), and spheres are fed while the next
     drawn one fits in it, D -= m; so after any event the fed mass is R t less at most one sphere's
     mass (while the box has room);
   - ``bed_height`` H_t m: the bed height H is the mean over the slot's columns (x strips two largest
     diameters wide, all z) of the highest centre in each (0 in an empty one), counting the spheres of
     the bed only: not those in the inlet box (a charge not yet released) nor those below it falling
     faster than sqrt(2 g R_min) (a sphere released at rest in the box leaves it at least that fast: a
     charge in flight). When H < H_t and no centre lies in the inlet box (the last charge has left it),
     the feed charges the mass that raises the bed to H_t at its own mean mass per height,
     M_bed (H_t - H) / H, to within one sphere's mass. The columns' mean sees a crater (a bed that
     ratholes above a narrow outlet), which a percentile of all the centres' y, held up by the spheres
     left on the sides, does not.

The draws of event k come from ``numpy.random.default_rng([particles.seed, FEED_STREAM, k])``: an event's
spheres depend on the seed, the event count and the bed, not on the run's history before it, so that a
resumed run (the counters in its checkpoint, `FlowCounters`) is the run never stopped, bit for bit.

A change of N makes a new `ParticleState` (`ParticleState.changed`): its force chunk count C is the bed's,
its list is rebuilt and its forces computed at the next step. The accounting: initial + fed - discharged =
current, in count exactly and in mass to round-off (`BedFlow.balance`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from tuyere.errors import CaseError, SimulationError
from tuyere.particles.state import ParticleState

#: separates the feed's random stream from the packing's (which takes the seed alone)
FEED_STREAM = 27
#: random positions tried for one sphere before the inlet box counts as full
ATTEMPTS = 100


@dataclass
class FlowCounters:
    """What the flow has done so far (a blast's checkpoint carries it): events, spheres and kg
    discharged and fed, the mass due and not fed yet (``rate``), the time of the last event (s), the
    bed it started from, and the events at which the inlet box was full."""

    initial: int = 0
    initial_kg: float = 0.0
    events: int = 0
    discharged: int = 0
    discharged_kg: float = 0.0
    fed: int = 0
    fed_kg: float = 0.0
    due_kg: float = 0.0
    last_time: float = 0.0
    full: int = 0

    def to_dict(self) -> dict:
        """The counters as JSON takes them (``FlowCounters(**d)`` gives them back, floats to the bit)."""
        return asdict(self)


class BedFlow:
    """The discharge and feed of a case (``case.flow``) on the particles (spheres or clumps) ``system`` steps.

    Parameters
    ----------
    case : tuyere.case.Case
        With ``flow`` set.
    system : tuyere.particles.DEMSystem
        Its walls and periodic z are what the feed places against.
    state : ParticleState
        The bed the flow starts from (the counters' initial count and mass).
    time : float
        The time of the start, s (of the blast: 0).
    """

    def __init__(self, case, system, state: ParticleState, time: float = 0.0):
        from tuyere.particles.shapes import case_template

        self.flow, self.particles = case.flow, case.particles
        #: the clump template at a volume-equivalent diameter of 1 m, None for spheres
        self.template = None if case.particles.shape == "sphere" else case_template(case)
        self.system = system
        self.z0, self.lz = system.lo[2], system.hi[2] - system.lo[2]
        self.length = case.domain.length
        self.counters = FlowCounters(initial=state.n_bodies, initial_kg=float(_particles(state)[1].sum()),
                                     last_time=time)

    def check_start(self, state: ParticleState) -> None:
        """`CaseError` for a discharge whose region holds the whole bed ``state`` (it would remove it at
        the first event)."""
        if self.flow.discharge is not None and self._discharged(state).all():
            raise CaseError(f"flow.discharge: the region holds all {state.n_bodies} particles of the bed: it would "
                            "remove the whole bed at the start")

    def _in_box(self, position) -> np.ndarray:
        """(N,) bool: the centres in the inlet box (z in the periodic slot)."""
        x = position.copy()
        x[:, 2] = self.z0 + np.mod(x[:, 2] - self.z0, self.lz)
        return np.all((x >= np.array(self.flow.feed.lo)) & (x <= np.array(self.flow.feed.hi)), axis=1)

    def bed(self, position, velocity) -> np.ndarray:
        """(N,) bool: the spheres of the bed (centres (N, 3) m, velocities (N, 3) m/s), those neither in
        the inlet box nor falling below it faster than sqrt(2 g R_min) (all of them without a feed)."""
        if self.flow.feed is None:
            return np.ones(len(position), bool)
        g = np.linalg.norm(self.system.gravity)
        fast = np.einsum("ij,ij->i", velocity, velocity) > 2 * g * self.particles.radius_min
        return ~self._in_box(position) & ~(fast & (position[:, 1] < self.flow.feed.lo[1]))

    def bed_height(self, state: ParticleState) -> float:
        """The bed height of ``state``, m (the module docstring): the mean over the columns (x strips of
        width 2 d_max, all z) of the highest centre of the bed's spheres (`bed`) in each, 0 in an empty one."""
        return self._height(state.position, state.velocity)

    def _height(self, position, velocity) -> float:
        y = position[self.bed(position, velocity)]
        n = max(1, math.floor(self.length / (4 * self.particles.radius_max)))
        column = np.clip((y[:, 0] / self.length * n).astype(np.int64), 0, n - 1)
        top = np.zeros(n)
        np.maximum.at(top, column, y[:, 1])
        return float(top.mean())

    def due(self, coupling_step: int) -> bool:
        """Whether coupling step ``coupling_step`` (counted from 1) ends with a flow event."""
        return coupling_step % self.flow.every == 0

    def _discharged(self, state) -> np.ndarray:
        """(P,) bool: the particles (spheres, or clumps by their centre of mass) in the discharge's region."""
        x = _particles(state)[0].copy()
        x[:, 2] = self.z0 + np.mod(x[:, 2] - self.z0, self.lz)
        return self.flow.discharge.contains(x)

    def apply(self, state: ParticleState, time: float) -> ParticleState:
        """One flow event at ``time`` (s): the state after it (``state`` itself when nothing changed)."""
        c = self.counters
        gone = np.zeros(state.n_bodies, bool)
        if self.flow.discharge is not None:
            gone = self._discharged(state)
            c.discharged += int(gone.sum())
            c.discharged_kg += float(_particles(state)[1][gone].sum())
        keep = ~gone if state.bodies is None else ~gone[state.body]
        added = self._feed(state, keep, time)
        c.events += 1
        c.last_time = time
        if not gone.any() and not added.count:
            return state
        if gone.all() and not added.count:
            raise SimulationError(f"flow.discharge: removed every particle at t = {time:.6g} s")
        fed = _particles(added)[1]
        c.fed += len(fed)
        c.fed_kg += float(fed.sum())
        if self.flow.feed is not None and self.flow.feed.rate is not None:
            c.due_kg -= float(fed.sum())
        return state.changed(keep, added)

    def _feed(self, state, keep, time) -> ParticleState:
        """The particles this event feeds, a fresh state (of no particle when it feeds none)."""
        f, c, p = self.flow.feed, self.counters, self.particles
        t = self.template
        if f is None:
            return self._added([], state)
        lo, hi = np.array(f.lo), np.array(f.hi)
        pos, rad = state.position[keep], state.radius[keep]
        if f.rate is not None:
            c.due_kg += f.rate * (time - c.last_time)
            mass = c.due_kg
        else:
            vel = state.velocity[keep]
            h = self._height(pos, vel)
            if h >= f.bed_height or h <= 0 or self._in_box(pos).any():
                return self._added([], state)
            mass = float(state.solid_volume()[keep][self.bed(pos, vel)].sum()) * p.density * (f.bed_height - h) / h
        rng = np.random.default_rng([p.seed, FEED_STREAM, c.events])
        reach = 2 * p.radius_max if t is None else 2 * t.bounding_radius * 2 * p.radius_max
        near = np.all((pos[:, :2] >= lo[:2] - reach) & (pos[:, :2] <= hi[:2] + reach), axis=1)
        pool_x, pool_r = list(pos[near]), list(rad[near])
        out, total = [], 0.0
        while True:
            d = rng.uniform(2 * p.radius_min, 2 * p.radius_max) if p.radius_min < p.radius_max else 2 * p.radius_max
            m = p.density * (math.pi / 6 * d**3 if t is None else float(t.sub_volumes.sum()) * d**3)
            if total + m > mass:
                break
            placed = self._place(rng, lo, hi, d, np.array(pool_x).reshape(-1, 3), np.array(pool_r))
            if placed is None:
                c.full += 1
                break
            pool_x += list(placed[0])
            pool_r += list(placed[1])
            out.append((d, *placed))
            total += m
        return self._added(out, state)

    def _added(self, out, state) -> ParticleState:
        """A fresh state of the particles ``out`` (diameter, sphere centres, radii, and for a clump its centre
        of mass and orientation, as `_place` gives them), of ``state``'s kind, walls and chunk count."""
        t, rho = self.template, self.particles.density
        kw = dict(n_walls=state.wall_shear.shape[1], capacity=0, chunks=state.chunk.shape[0] - 1)
        if t is None:
            return ParticleState.create(np.array([o[1][0] for o in out]).reshape(-1, 3), [o[2][0] for o in out],
                                        rho, **kw)
        d = np.array([o[0] for o in out])
        return ParticleState.create_clumps(
            np.array([o[3][0] for o in out]).reshape(-1, 3), np.array([o[3][1] for o in out]).reshape(-1, 4),
            offset=(t.centres[None] * d[:, None, None]).reshape(-1, 3), radius=(t.radii[None] * d[:, None]).ravel(),
            share=(t.sub_volumes[None] * d[:, None] ** 3).ravel(), start=np.arange(len(d) + 1) * t.count,
            inertia=(t.principal_inertia[None] * d[:, None] ** 5).reshape(-1, 3), density=rho, **kw)

    def _place(self, rng, lo, hi, d, pool_x, pool_r):
        """A particle of volume-equivalent diameter ``d`` in the box lo..hi clear of the spheres ``pool_x``,
        ``pool_r`` and the walls: its spheres' centres (S, 3) and radii (S,), and for a clump its centre
        of mass and orientation (w, x, y, z); or None."""
        t = self.template
        bound = d / 2 if t is None else t.bounding_radius * d
        for _ in range(ATTEMPTS):
            x = lo + bound + rng.random(3) * (hi - lo - 2 * bound)
            if t is None:
                c, r, body = x[None], np.array([d / 2]), None
            else:
                q = rng.normal(size=4)
                q /= np.linalg.norm(q)
                rot = Rotation.from_quat(q[[1, 2, 3, 0]]).as_matrix()  # scipy: scalar last
                c, r, body = x + t.centres @ rot.T * d, t.radii * d, (x, q)
            if all(self._clear(ck, rk, pool_x, pool_r) for ck, rk in zip(c, r)):
                return c, r, body
        return None

    def _clear(self, x, r, pool_x, pool_r) -> bool:
        """Whether a sphere at ``x`` of radius ``r`` overlaps none of ``pool_x``, ``pool_r`` and no wall."""
        dx = pool_x - x
        dx[:, 2] -= self.lz * np.round(dx[:, 2] / self.lz)
        if np.any(np.einsum("ij,ij->i", dx, dx) < (pool_r + r) ** 2):
            return False
        return all(_wall_gap(w, x) >= r for w in self.system.walls)

    def balance(self, state: ParticleState) -> dict:
        """The accounting of ``summary.json``'s ``flow``: counts and kg discharged and fed, the bed's now,
        and the balance initial + fed - discharged - current (count: 0 exactly; kg: 0 to round-off,
        `SimulationError` beyond 1e-9 of the mass that went through)."""
        c = self.counters
        now_kg = float(_particles(state)[1].sum())
        count = c.initial + c.fed - c.discharged - state.n_bodies
        kg = c.initial_kg + c.fed_kg - c.discharged_kg - now_kg
        if count != 0 or abs(kg) > 1e-9 * (c.initial_kg + c.fed_kg):
            raise SimulationError(f"flow: the mass balance does not close: initial {c.initial} ({c.initial_kg:.9g} kg) "
                                  f"+ fed {c.fed} ({c.fed_kg:.9g} kg) - discharged {c.discharged} "
                                  f"({c.discharged_kg:.9g} kg) != current {state.n_bodies} ({now_kg:.9g} kg)")
        return {**c.to_dict(), "current": state.n_bodies, "current_kg": now_kg, "balance": count, "balance_kg": kg}


def _particles(state: ParticleState) -> tuple[np.ndarray, np.ndarray]:
    """Centres (P, 3) m and masses (P,) kg of the particles: the spheres, or the clumps (centres of mass)."""
    if state.bodies is None:
        return state.position, state.mass
    return state.bodies.position, state.bodies.mass


def _wall_gap(wall, x) -> float:
    """Distance from the point ``x`` to a `tuyere.particles.system.Wall` (plane: signed, along its normal), m."""
    a, b = np.array(wall.a), np.array(wall.b)
    if wall.kind == "plane":
        return float((x - a) @ b)
    return float(np.linalg.norm(x - np.clip(x, a, b)))


def discharge_rate(frames, initial_kg: float, window=None) -> float | None:
    """The discharge rate W = -dM/dt, kg/s: the slope of a least-squares line through the bed's mass
    M(t) = initial + fed - discharged (kg) at the frames ``[t s, N, fed kg, discharged kg]`` (`BlastRun`'s
    ``flow_frames``) with t in ``window`` [t0, t1] s (default all); None with fewer than 3 frames in it."""
    f = np.asarray(frames, float).reshape(-1, 4)
    if window is not None:
        f = f[(f[:, 0] >= window[0]) & (f[:, 0] <= window[1])]
    if len(f) < 3:
        return None
    return float(-np.polyfit(f[:, 0], initial_kg + f[:, 2] - f[:, 3], 1)[0])
