"""The blast schedule: plateaus of the tip velocity, and the inlet velocity u_in(t) they make.

A schedule is a list of plateaus ``[velocity m/s, duration s]`` blown one after
another from the settled bed (`blast.schedule`; `blast.velocity` is the
one-plateau shorthand ``[[velocity, time.end]]``). Plateau k holds velocity v_k
over (t_{k-1}, t_k], with t_k the sum of the first k + 1 durations and
t_{-1} = 0. The velocity reaches each plateau by a linear ramp that starts at
the plateau's start: from 0 over ``blast.ramp_time`` into the first, from
v_{k-1} over ``blast.ramp_s`` into each later one (`inlet_velocity`). The void of
a plateau is measured over its last part, ``morphology.plateau_window`` of its
duration (`Plateau.window`).

>>> ps = plateaus([[40.0, 0.5], [70.0, 0.5], [40.0, 0.5]])
>>> [(p.velocity, p.direction, p.window) for p in ps]
[(40.0, 'up', (0.25, 0.5)), (70.0, 'up', (0.75, 1.0)), (40.0, 'down', (1.25, 1.5))]
>>> [inlet_velocity(t, ps, ramp_s=0.25) for t in (0.5, 0.625, 0.75, 2.0)]
[40.0, 55.0, 70.0, 40.0]
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

#: what a plateau does against the one before it (the first: against the gas at rest)
DIRECTIONS = ("up", "down", "hold")


@dataclass(frozen=True)
class Plateau:
    """One plateau of a schedule: ``velocity`` (m/s) over (``start``, ``end``] (s),
    its void measured over ``window`` = (t0, t1) (s), ``direction`` against the
    previous plateau's velocity (`direction`)."""

    velocity: float
    start: float
    end: float
    window: tuple[float, float]
    direction: str


def direction(previous: float, velocity: float) -> str:
    """``"up"``, ``"down"`` or ``"hold"``: ``velocity`` against ``previous`` (m/s)."""
    return "up" if velocity > previous else "down" if velocity < previous else "hold"


def plateaus(schedule, *, window_fraction: float = 0.5) -> list[Plateau]:
    """The plateaus of ``schedule`` (pairs ``[velocity m/s, duration s]``) in order.

    Plateau k starts where k - 1 ends (the first at t = 0) and is measured over
    its last ``window_fraction`` of its duration: (t_k - f d_k, t_k).
    """
    out, t, previous = [], 0.0, 0.0
    for velocity, duration in schedule:
        velocity, end = float(velocity), t + float(duration)
        out.append(Plateau(velocity, t, end, (end - window_fraction * float(duration), end),
                           direction(previous, velocity)))
        t, previous = end, velocity
    return out


def inlet_velocity(t: float, plateaus: list[Plateau], *, ramp_time: float = 0.0, ramp_s: float = 0.0) -> float:
    """u_in(t), the blast velocity at the tuyere tip at blast time ``t`` (s), m/s.

    On the first plateau u_in = v_0 min(1, t / ramp_time) (v_0 at once for
    ramp_time = 0); on plateau k ≥ 1, which starts at t_{k-1},

        u_in(t) = v_{k-1} + (v_k - v_{k-1}) min(1, (t - t_{k-1}) / ramp_s)

    (v_k at once for ramp_s = 0); after the last plateau its velocity holds.
    A function of t alone: a run resumed at any t blows what the run that was
    not stopped blew.
    """
    ends = [p.end for p in plateaus]
    k = min(bisect.bisect_left(ends, t), len(plateaus) - 1)  # the first plateau with t <= its end
    p = plateaus[k]
    if k == 0:
        return p.velocity * min(1.0, t / ramp_time) if ramp_time > 0 else p.velocity
    previous = plateaus[k - 1].velocity
    if ramp_s > 0:
        return previous + (p.velocity - previous) * min(1.0, (t - p.start) / ramp_s)
    return p.velocity


def label(plateaus: list[Plateau]) -> str:
    """The velocities in order, for titles and logs: ``"40 → 70 → 40 m/s"`` (one plateau: ``"100 m/s"``)."""
    return " → ".join(f"{p.velocity:g}" for p in plateaus) + " m/s"
