"""Particles in and out: a bed that drains through a discharge and is fed at the top (the case's ``[flow]``).

At each flow event (every ``flow.every`` coupling steps of the blast, between two kernel runs):

1. the discharge removes every sphere whose centre lies in its region (`tuyere.case.Discharge.contains`;
   z taken in the periodic slot);
2. the feed adds spheres at rest in its box, drawn from the case's size distribution (uniform radius in
   [d_min/2, d_max/2], or d/2) of the case's material, each placed by random sequential addition: a
   centre uniform in the box shrunk by its radius, taken when it overlaps no sphere (the periodic z
   minimum image), no wall and no sphere placed before it, else drawn again, up to `ATTEMPTS` times (the
   box is then full: the event feeds no more). What is fed:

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
    """The discharge and feed of a case (``case.flow``) on the spheres that ``system`` steps.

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
        if state.bodies is not None:
            raise CaseError("flow: the discharge and the feed take spheres only; a bed of clumps is not supported")
        self.flow, self.particles = case.flow, case.particles
        self.system = system
        self.z0, self.lz = system.lo[2], system.hi[2] - system.lo[2]
        self.length = case.domain.length
        self.counters = FlowCounters(initial=state.count, initial_kg=float(state.mass.sum()), last_time=time)

    def check_start(self, state: ParticleState) -> None:
        """`CaseError` for a discharge whose region holds the whole bed ``state`` (it would remove it at
        the first event)."""
        if self.flow.discharge is not None and self._discharged(state).all():
            raise CaseError(f"flow.discharge: the region holds all {state.count} particles of the bed: it would "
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
        x = state.position.copy()
        x[:, 2] = self.z0 + np.mod(x[:, 2] - self.z0, self.lz)
        return self.flow.discharge.contains(x)

    def apply(self, state: ParticleState, time: float) -> ParticleState:
        """One flow event at ``time`` (s): the state after it (``state`` itself when nothing changed)."""
        c = self.counters
        keep = np.ones(state.count, bool)
        if self.flow.discharge is not None:
            keep = ~self._discharged(state)
            c.discharged += int((~keep).sum())
            c.discharged_kg += float(state.mass[~keep].sum())
        position, radius = self._feed(state, keep, time)
        c.events += 1
        c.last_time = time
        if keep.all() and not len(radius):
            return state
        if not keep.any() and not len(radius):
            raise SimulationError(f"flow.discharge: removed every particle at t = {time:.6g} s")
        new = state.changed(keep, position, radius, self.particles.density)
        fed = new.mass[keep.sum():]
        c.fed += len(fed)
        c.fed_kg += float(fed.sum())
        if self.flow.feed is not None and self.flow.feed.rate is not None:
            c.due_kg -= float(fed.sum())
        return new

    def _feed(self, state, keep, time) -> tuple[np.ndarray, np.ndarray]:
        """Centres (K, 3) m and radii (K,) m of the spheres this event feeds."""
        f, c = self.flow.feed, self.counters
        none = np.zeros((0, 3)), np.zeros(0)
        if f is None:
            return none
        lo, hi = np.array(f.lo), np.array(f.hi)
        pos, rad = state.position[keep], state.radius[keep]
        if f.rate is not None:
            c.due_kg += f.rate * (time - c.last_time)
            mass = c.due_kg
        else:
            vel, mass = state.velocity[keep], state.mass[keep]
            h = self._height(pos, vel)
            if h >= f.bed_height or h <= 0 or self._in_box(pos).any():
                return none
            mass = float(mass[self.bed(pos, vel)].sum()) * (f.bed_height - h) / h
        rng = np.random.default_rng([self.particles.seed, FEED_STREAM, c.events])
        p = self.particles
        rho = p.density
        r_max = p.radius_max
        near = np.all((pos[:, :2] >= lo[:2] - 2 * r_max) & (pos[:, :2] <= hi[:2] + 2 * r_max), axis=1)
        pool_x, pool_r = list(pos[near]), list(rad[near])
        out_x, out_r, total = [], [], 0.0
        while True:
            r = rng.uniform(p.radius_min, p.radius_max) if p.radius_min < p.radius_max else p.radius_max
            m = 4.0 / 3.0 * math.pi * r**3 * rho
            if total + m > mass:
                break
            x = self._place(rng, lo + r, hi - r, r, np.array(pool_x).reshape(-1, 3), np.array(pool_r))
            if x is None:
                c.full += 1
                break
            pool_x.append(x)
            pool_r.append(r)
            out_x.append(x)
            out_r.append(r)
            total += m
        return np.array(out_x).reshape(-1, 3), np.array(out_r)

    def _place(self, rng, lo, hi, r, pool_x, pool_r):
        """A centre in lo..hi clear of the spheres ``pool_x``, ``pool_r`` and the walls, or None."""
        for _ in range(ATTEMPTS):
            x = lo + rng.random(3) * (hi - lo)
            d = pool_x - x
            d[:, 2] -= self.lz * np.round(d[:, 2] / self.lz)
            if np.any(np.einsum("ij,ij->i", d, d) < (pool_r + r) ** 2):
                continue
            if all(_wall_gap(w, x) >= r for w in self.system.walls):
                return x
        return None

    def balance(self, state: ParticleState) -> dict:
        """The accounting of ``summary.json``'s ``flow``: counts and kg discharged and fed, the bed's now,
        and the balance initial + fed - discharged - current (count: 0 exactly; kg: 0 to round-off,
        `SimulationError` beyond 1e-9 of the mass that went through)."""
        c = self.counters
        now_kg = float(state.mass.sum())
        count = c.initial + c.fed - c.discharged - state.count
        kg = c.initial_kg + c.fed_kg - c.discharged_kg - now_kg
        if count != 0 or abs(kg) > 1e-9 * (c.initial_kg + c.fed_kg):
            raise SimulationError(f"flow: the mass balance does not close: initial {c.initial} ({c.initial_kg:.9g} kg) "
                                  f"+ fed {c.fed} ({c.fed_kg:.9g} kg) - discharged {c.discharged} "
                                  f"({c.discharged_kg:.9g} kg) != current {state.count} ({now_kg:.9g} kg)")
        return {**c.to_dict(), "current": state.count, "current_kg": now_kg, "balance": count, "balance_kg": kg}


def _wall_gap(wall, x) -> float:
    """Distance from the point ``x`` to a `tuyere.particles.system.Wall` (plane: signed, along its normal), m."""
    a, b = np.array(wall.a), np.array(wall.b)
    if wall.kind == "plane":
        return float((x - a) @ b)
    return float(np.linalg.norm(x - np.clip(x, a, b)))
