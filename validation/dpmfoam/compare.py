#!/usr/bin/env python3
"""tuyere and DPMFoam on the cut-down cold model, side by side (issue 15, item 3).

Reads a tuyere run directory (``tuyere run validation/dpmfoam/tuyere-cutdown.toml``)
and a DPMFoam run directory (``validation/dpmfoam/run.sh``, converted to
``RUN/tuyere`` and analysed by ``tuyere morph RUN/tuyere``), and prints, over
the same window of the blast:

* the void at P > 50 % (depth x height, mm) and at the best-matched level,
  both from ``tuyere morph`` on each code's own particle snapshots;
* the bed's pressure drop, Pa: tuyere's ``bed_pressure_drop_pa`` (inlet minus
  outlet, modified pressure) and DPMFoam's inlet patch mean of the kinematic
  p times the gas density (the outlet is p = 0; the gas column's hydrostatic
  2.4 Pa is left in), both as the median over the window;
* the bed at the blast's start: height (the 99th percentile of y + r, m) and
  bulk solid fraction (sphere volume over slot width x thickness x height);
* the share of the spheres above the bed's starting height at the window's
  end (the eruption's measure, %);
* the gas volume flow in, m3/s (tuyere: velocity x the inlet's area on its grid;
  DPMFoam: the ``flowIn`` function object).

    python validation/dpmfoam/compare.py --tuyere runs/cut-B --dpmfoam runs/dpm-886 --window 0.2:0.4
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def _morph(run: Path) -> dict:
    path = run / "morphology" / "morphology.json"
    if not path.is_file():
        raise SystemExit(f"{path}: not found; run `tuyere morph {run}` first")
    m = json.loads(path.read_text())
    lv = m["levels"]
    best = lv.get(str(m["best_level"]), {"depth_mm": 0.0, "height_mm": 0.0})  # None: no void at any level
    return {"void_p50_mm": [lv["50"]["depth_mm"] or 0.0, lv["50"]["height_mm"] or 0.0],
            "best_level": m["best_level"], "void_best_mm": [best["depth_mm"] or 0.0, best["height_mm"] or 0.0],
            "frames": m["frames"]}


def _bed(run: Path, width: float, thickness: float, t_end: float) -> dict:
    from tuyere.io.snapshots import list_snapshots, read_particle_snapshot, snapshot_times

    snaps = list_snapshots(run)
    times = snapshot_times(snaps)
    first = read_particle_snapshot(snaps[0])
    end = read_particle_snapshot(snaps[max(i for i, t in enumerate(times) if t <= t_end + 1e-9)])
    top = np.percentile(first["position"][:, 1] + first["radius"], 99)
    solid = (4.0 / 3.0 * np.pi * first["radius"] ** 3).sum() / (width * thickness * top)
    above = 100.0 * np.mean(end["position"][:, 1] > top)
    return {"bed_height_m": float(top), "solid_fraction": float(solid), "above_bed_percent_end": float(above)}


def _series(path: Path) -> np.ndarray:
    rows = [line.split() for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]
    return np.array(rows, float)


def _postprocessing(run: Path, name: str) -> np.ndarray:
    files = sorted((run / "postProcessing" / name).glob("*/surfaceFieldValue.dat"), key=lambda p: float(p.parent.name))
    if not files:
        raise SystemExit(f"{run}/postProcessing/{name}: not found")
    return np.concatenate([_series(f) for f in files])


def tuyere_side(run: Path, window) -> dict:
    from tuyere.case import load_case
    from tuyere.gas.grid import GasGrid

    summary = json.loads((run / "summary.json").read_text())
    case = load_case(run / "case.toml")
    dp = np.array(summary["bed_pressure_drop_pa"])
    inw = (dp[:, 0] >= window[0] - 1e-9) & (dp[:, 0] <= window[1] + 1e-9)
    flow = case.blast.velocity * GasGrid.from_case(case).inlet_area
    return {"code": "tuyere", "run": str(run), **_morph(run), "bed_dp_pa_median": float(np.median(dp[inw, 1])),
            "flow_in_m3_s": float(flow), "wall_time_s": summary.get("blast_wall_time_s"),
            **_bed(run, case.domain.length, case.domain.thickness, window[1])}


def dpmfoam_side(run: Path, window, rho: float) -> dict:
    from tuyere.case import load_case

    t0 = float((run / "blast_start").read_text().split()[0])
    conv = run / "tuyere"
    case = load_case(conv / "case.toml", force=True)  # its dem.step is DPMFoam's gas step
    p = _postprocessing(run, "inletPressure")
    t = p[:, 0] - t0
    inw = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    q = _postprocessing(run, "flowIn")
    tq = q[:, 0] - t0
    qin = (tq >= window[0] - 1e-9) & (tq <= window[1] + 1e-9)
    log = (run / "log.run").read_text().splitlines()
    wall = [float(line.split("blast done: ")[1].split()[0]) for line in log if "blast done:" in line]
    return {"code": "DPMFoam", "run": str(run), **_morph(conv), "bed_dp_pa_median": float(np.median(p[inw, 1]) * rho),
            "flow_in_m3_s": float(np.median(np.abs(q[qin, 1]))), "wall_time_s": wall[-1] if wall else None,
            **_bed(conv, case.domain.length, case.domain.thickness, window[1])}


def table(rows) -> str:
    head = ("| code | void P > 50 % (mm) | best level: void (mm) | bed Δp median (Pa) | bed at start: height (mm), "
            "solid fraction | spheres above it at the end | flow in (m³/s) | blast wall time |")
    out = [head, "|" + " --- |" * 8]
    for r in rows:
        wall = "" if r["wall_time_s"] is None else f"{r['wall_time_s']:.0f} s"
        best = ("none" if r["best_level"] is None else
                f"P > {r['best_level']} %: {r['void_best_mm'][0]:.1f} × {r['void_best_mm'][1]:.1f}")
        out.append(f"| {r['code']} | {r['void_p50_mm'][0]:.1f} × {r['void_p50_mm'][1]:.1f} | {best} | "
                   f"{r['bed_dp_pa_median']:.0f} | {1e3 * r['bed_height_m']:.0f}, {r['solid_fraction']:.3f} | "
                   f"{r['above_bed_percent_end']:.1f} % | {r['flow_in_m3_s']:.3e} | {wall} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tuyere", type=Path, action="append", default=[], help="tuyere run directory (repeatable)")
    ap.add_argument("--dpmfoam", type=Path, action="append", default=[], help="DPMFoam run directory (repeatable)")
    ap.add_argument("--window", default="0.2:0.4", help="T0:T1, s since the blast's start [0.2:0.4]")
    ap.add_argument("--rho", type=float, default=1.23, help="gas density, kg/m3 [1.23]")
    ap.add_argument("--json", action="store_true", help="one JSON object per line instead of the table")
    a = ap.parse_args(argv)
    window = tuple(float(x) for x in a.window.split(":"))
    rows = [tuyere_side(r, window) for r in a.tuyere] + [dpmfoam_side(r, window, a.rho) for r in a.dpmfoam]
    print("\n".join(json.dumps(r) for r in rows) if a.json else table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
