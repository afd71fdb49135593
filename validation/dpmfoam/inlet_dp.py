#!/usr/bin/env python3
"""The inlet pressure drop of tuyere and DPMFoam runs over one window of the blast, side by side.

    python validation/dpmfoam/inlet_dp.py RUN [RUN ...] [--window 0.02:0.03]

A tuyere run directory (``tuyere run``) gives its ``bed_pressure_drop_pa`` series (summary.json: the
mean pressure of the cells in front of the inlet minus the outlet's, modified pressure, one value a
frame); a DPMFoam run directory (``validation/dpmfoam/run.sh``) its ``inletPressure`` function object
(the inlet patch's area mean of the kinematic p, every 10 steps) times the gas density 1.23 kg/m3, its
times counted from the ``blast_start`` file's. Prints per run one JSON object: the median over the
window (blast time, s), Pa, and the number of values it holds. DPMFoam's p keeps the gas column's
hydrostatic head (2.4 Pa over the 200 mm slot), tuyere's does not.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

RHO_G = 1.23


def series(run: Path) -> tuple[str, np.ndarray]:
    """(code, rows of [blast time s, inlet dp Pa])."""
    summary = run / "summary.json"
    if summary.is_file() and "bed_pressure_drop_pa" in json.loads(summary.read_text()):
        return "tuyere", np.array(json.loads(summary.read_text())["bed_pressure_drop_pa"], float)
    files = sorted((run / "postProcessing" / "inletPressure").glob("*/surfaceFieldValue.dat"),
                   key=lambda p: float(p.parent.name))
    if not files or not (run / "blast_start").is_file():
        raise SystemExit(f"{run}: neither a tuyere run (summary.json with bed_pressure_drop_pa) nor a DPMFoam "
                         "blast (postProcessing/inletPressure and blast_start)")
    rows = [line.split() for f in files for line in f.read_text().splitlines()
            if line.strip() and not line.startswith("#")]
    a = np.array(rows, float)
    start = float((run / "blast_start").read_text().split()[0])
    return "DPMFoam", np.column_stack([a[:, 0] - start, a[:, 1] * RHO_G])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--window", default="0.02:0.03", help="T0:T1, s of blast [0.02:0.03]")
    a = ap.parse_args(argv)
    t0, t1 = map(float, a.window.split(":"))
    for run in a.runs:
        code, s = series(run)
        sel = (s[:, 0] >= t0 - 1e-9) & (s[:, 0] <= t1 + 1e-9)
        if not sel.any():
            raise SystemExit(f"{run}: no inlet pressure in the window {t0}-{t1} s")
        print(json.dumps({"run": str(run), "code": code, "window_s": [t0, t1], "values": int(sel.sum()),
                          "inlet_dp_pa": round(float(np.median(s[sel, 1])), 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
