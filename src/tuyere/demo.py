"""The demo case (`tuyere demo`) and the check that a run's void is a raceway
closed under an intact bed surface.

**The case** is the `tiny` preset, its bed and its settle untouched (so the
demo shares tiny's cached settled bed), with `DEMO_OVERRIDES`: a 50 m/s blast
for 1 s, the void measured over 0.5-1 s, and a view framed to show the bed's
surface (`framing`). Why 50 m/s (docs/validation.md, "`tuyere demo`"): tiny's bed
(1 850 spheres of 20 mm, settled to 0.564 m at solid fraction 0.534) reaches
Ergun's minimum fluidisation when the blast, spread over the slot's
0.6 x 0.0443 m, equals U_mf = 3.95 m/s, i.e. at 53.5 m/s in the 44.3 mm tip
(`tuyere similarity`). At 50 m/s (U/U_mf = 0.94) the bed's pressure drop is
about 0.65 of its weight per area and the void is a raceway under a surface at
rest; at 55 m/s the bed above the tuyere lifts, and at tiny's own 100 m/s the
whole bed is blown out of the slot.

**The check** (`raceway_closure`) reads a run's frames: the raceway is closed
under an intact surface when

- its top at P > 50 % lies at least `COVER_MIN_DIAMETERS` particle diameters
  under the bed surface (the surface's median over the analysis window);
- the surface rose during the blast by the void's own volume and no more:
  the *lift*, surface rise - A / L (A the void's area at P > 50 %, L the
  slot's length: the rise of a bed whose packing is unchanged and whose void
  spans the slot's thickness, as tiny's tuyere does), is at most
  `LIFT_MAX_DIAMETERS` diameters;
- the surface is at rest over the window: the medians of its two halves differ
  by at most `DRIFT_MAX_DIAMETERS` diameters;
- and the view shows the void whole (its top below the view's top row).

Each figure is a median over frames or the P > 50 % void itself, not one frame
of the chaotic trajectory. The surface is `bed_statistics`' ``bed_height_m``
of each frame (where the horizontally averaged solid fraction falls to half
the bulk's).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from tuyere.case import Case, bed_volume_estimate, load_case

#: the preset the demo blows, and what the demo changes in it
DEMO_PRESET = "tiny"
DEMO_OVERRIDES = ("blast.velocity=50", "time.end=1.0", "morphology.window=[0.5, 1.0]")
#: free board shown above the settled bed surface, particle diameters
SURFACE_MARGIN_DIAMETERS = 5.0
#: the loosest settled packing of equal spheres: frames the view before the bed is settled
LOOSE_SOLID_FRACTION = 0.5

#: the criteria of `raceway_closure`, particle diameters
COVER_MIN_DIAMETERS = 5.0
LIFT_MAX_DIAMETERS = 1.0
DRIFT_MAX_DIAMETERS = 0.5


def framing(case: Case, bed_height: float, margin: float) -> list[str]:
    """Overrides of ``morphology.view`` and ``morphology.image_size`` that show ``case``'s bed to
    ``bed_height + margin`` (m), at the case's pixel size and x range.

    The view keeps x0, x1, y0 and the width in px; its top is the first whole
    pixel at or above ``bed_height + margin``, so the pixels stay square.

    Examples
    --------
    >>> from tuyere.case import load_case
    >>> framing(load_case("tiny"), 0.564, 0.1)
    ['morphology.view=[0.0, 0.6, 0.0, 0.6646875]', 'morphology.image_size=[640, 709]']
    """
    x0, x1, y0, _ = case.morphology.view
    width = case.morphology.image_size[0]
    dx = (x1 - x0) / width
    rows = math.ceil((bed_height + margin - y0) / dx - 1e-9)
    return [f"morphology.view=[{x0!r}, {x1!r}, {y0!r}, {y0 + rows * dx!r}]",
            f"morphology.image_size=[{width}, {rows}]"]


def demo_case(bed_height: float | None = None) -> Case:
    """`DEMO_PRESET` with `DEMO_OVERRIDES`, its view framed `SURFACE_MARGIN_DIAMETERS` above ``bed_height``.

    ``bed_height`` (m): the settled bed's surface; None frames the view above
    the height the bed would reach at `LOOSE_SOLID_FRACTION`.
    """
    case = load_case(DEMO_PRESET, list(DEMO_OVERRIDES))
    if bed_height is None:
        bed_height = bed_volume_estimate(case, LOOSE_SOLID_FRACTION)
    margin = SURFACE_MARGIN_DIAMETERS * case.particles.diameter
    return load_case(DEMO_PRESET, [*DEMO_OVERRIDES, *framing(case, bed_height, margin)])


def surface_height(position, radius, case: Case) -> float:
    """The bed surface of one frame, m: `bed_statistics`' ``bed_height_m``."""
    from tuyere.particles import ParticleState, bed_statistics
    from tuyere.particles.system import slot_walls

    state = ParticleState.create(np.asarray(position, float), np.asarray(radius, float), case.particles.density,
                                 n_walls=len(slot_walls(case)))
    return bed_statistics(state, case)["bed_height_m"]


def raceway_closure(run_dir: str | Path, *, level: float = 50.0, void: np.ndarray | None = None) -> dict:
    """Whether a run's void is a raceway closed under an intact bed surface (module docstring).

    Parameters
    ----------
    run_dir : path
        A blasted run: ``case.toml`` and the particle snapshots.
    level : float
        The P_pix,w level of the void, %.
    void : ndarray of bool, optional
        That void over the case's morphology view (``MorphologyResult.voids``), where the run's morphology
        has just found it; default: the morphology is run again on the window, at ``level`` alone.

    Returns
    -------
    dict
        ``closed`` (bool) and ``failed`` (the criteria not met, in words);
        lengths in m: ``surface_settled_m`` (frame 0), ``surface_m`` (median
        over the window), ``surface_drift_m``, ``surface_rise_m``,
        ``void_rise_m`` (A / L), ``lift_m``, ``void_top_m`` (None without a
        void), ``cover_m``, ``view_top_m``, ``surface_max_m`` (highest over the
        window); ``cover_diameters``, ``lift_diameters``,
        ``drift_diameters``; ``void_area_mm2``, ``window_s``, ``frames``.
    """
    from tuyere.io.rundir import RunDir
    from tuyere.io.snapshots import list_snapshots, read_particle_snapshot
    from tuyere.morphology.analysis import level_label
    from tuyere.morphology.render import View
    from tuyere.runner import analyse_run

    run_dir = Path(run_dir)
    if void is None:  # CaseError for a folder without a run or frames in the window
        void = analyse_run(run_dir, levels=[level]).voids[level_label(level)]
    case = load_case(RunDir(run_dir).case_file, force=True)
    view = View.from_case(case)
    d = case.particles.diameter
    t0, t1 = case.morphology.window
    eps = 1e-9 * max(1.0, abs(t1))
    snaps = [read_particle_snapshot(p) for p in list_snapshots(run_dir)]
    settled = surface_height(snaps[0]["position"], snaps[0]["radius"], case)
    window = [s for s in snaps if t0 - eps <= s["time"] <= t1 + eps]
    heights = np.array([surface_height(s["position"], s["radius"], case) for s in window])
    half = len(heights) // 2
    surface = float(np.median(heights))
    drift = abs(float(np.median(heights[len(heights) - half:]) - np.median(heights[:half]))) if half else 0.0

    area_mm2 = float(np.count_nonzero(void)) * view.mm_per_px ** 2
    rows = np.flatnonzero(void.any(axis=1))
    top = float(view.y1 - rows.min() * view.dy) if rows.size else None
    void_rise = area_mm2 * 1e-6 / case.domain.length
    rise = surface - settled
    out = {
        "level": level, "window_s": [t0, t1], "frames": len(window), "particle_diameter_m": d,
        "surface_settled_m": settled, "surface_m": surface, "surface_max_m": float(heights.max()),
        "surface_drift_m": drift, "surface_rise_m": rise, "void_area_mm2": area_mm2, "void_rise_m": void_rise,
        "lift_m": rise - void_rise, "void_top_m": top, "cover_m": None if top is None else surface - top,
        "view_top_m": view.y1,
    }
    out["cover_diameters"] = None if top is None else out["cover_m"] / d
    out["lift_diameters"] = out["lift_m"] / d
    out["drift_diameters"] = drift / d
    failed = []
    if top is None:
        failed.append(f"no void at P > {level:g} %")
    elif top > view.y1 - 1.5 * view.dy:
        failed.append(f"the void reaches the view's top (y = {view.y1:.3f} m): open to the free board "
                      "above the bed, or cut by the view")
    elif out["cover_diameters"] < COVER_MIN_DIAMETERS:
        failed.append(f"the void's top is {out['cover_diameters']:.1f} diameters under the surface "
                      f"(at least {COVER_MIN_DIAMETERS:g} expected)")
    if out["lift_diameters"] > LIFT_MAX_DIAMETERS:  # a rise below the void's volume: the bed packed closer
        failed.append(f"the surface rose {1000 * rise:.0f} mm, {out['lift_diameters']:.1f} diameters more than "
                      f"the void's own volume ({1000 * void_rise:.0f} mm): the bed was lifted")
    if out["drift_diameters"] > DRIFT_MAX_DIAMETERS:
        failed.append(f"the surface moved {1000 * drift:.0f} mm within the window (at most "
                      f"{DRIFT_MAX_DIAMETERS:g} diameters expected): the bed is not at rest")
    out["failed"] = failed
    out["closed"] = not failed
    return out
