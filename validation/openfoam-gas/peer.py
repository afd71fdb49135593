#!/usr/bin/env python3
"""tuyere's gas bench and OpenFOAM's pimpleFoam side by side (issue 26, "A peer beside every timing").

Runs `tuyere bench cfd` (the case's gas over a frozen bed: 20 untimed steps, then --steps timed
ones at gas.courant) and then pimpleFoam on the same grid, tip, blast and bed from t = 0 to the end
of tuyere's window, timed over that same window (tuyere.openfoam writes and runs the case: the
bed an explicitPorositySource of type DarcyForchheimer, k-epsilon, Courant 1). It prints both
rates (wall s per simulated s), their ratio (tuyere's speed over pimpleFoam's), and two pressures
that say whether the two codes did the same work: the jet's inlet pressure and the bed's pressure
at the far side of the floor.

The bed's Ergun law, per unit volume, U superficial, ε the void fraction, d_p the diameter::

    -dp/dx = 150 μ (1-ε)²/(ε³ d_p²) U + 1.75 ρ (1-ε)/(ε³ d_p) |U| U

against DarcyForchheimer's (μ d + ρ |U| f/2) U gives d = 150 (1-ε)²/(ε³ d_p²) (1/m²) and
f = 3.5 (1-ε)/(ε³ d_p) (1/m): 527 344 and 820.3 for paper-slot's ε 0.4 and 40 mm spheres.

    NUMBA_NUM_THREADS=1 python validation/openfoam-gas/peer.py [--case paper-slot] [--steps 200]
        [--bed-height 3.5] [--set KEY=VALUE ...] [--keep DIR] [--json]

pimpleFoam runs serial (one process). Bad input or no OpenFOAM: one line, exit 2.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from tuyere import openfoam
from tuyere.errors import TuyereError


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints the usage too)
        print(f"error: {message}", file=sys.stderr)
        sys.exit(2)


def machine() -> dict:
    """lscpu's model and CPU count, the load averages (1, 5, 15 min) and NUMBA_NUM_THREADS."""
    info = {}
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            key, _, value = line.partition(":")
            if key.strip() in ("Model name", "CPU(s)"):
                info[key.strip()] = value.strip()
    except OSError:
        pass
    return {"cpu": info.get("Model name", "?"), "cpus": info.get("CPU(s)", "?"),
            "load_1_5_15": [round(x, 2) for x in os.getloadavg()],
            "numba_threads": os.environ.get("NUMBA_NUM_THREADS", "(all)")}


def bench(case_name, steps, bed_height, overrides, keep=None) -> dict:
    """The two codes back to back: tuyere's bench, then the peer over the same window."""
    from tuyere.case import load_case
    from tuyere.cli.gas import cfd_bench, floor_pressure

    case = load_case(case_name, overrides)
    load_before = machine()["load_1_5_15"]
    out, state = cfd_bench(case, steps, bed_height)
    peer = openfoam.peer_fields(case, bed_height=bed_height, start=state.time - out["simulated_s"], end=state.time,
                                rate=out["wall_s_per_simulated_s"], directory=keep)
    return {**out, "floor_pressure_pa": floor_pressure(state), **peer,
            "machine": {**machine(), "load_before_1_5_15": load_before}}


def report(r: dict) -> str:
    rows = [("", "tuyere", "pimpleFoam"),
            ("wall s per simulated s", f"{r['wall_s_per_simulated_s']:.4g}", f"{r['peer_wall_s_per_simulated_s']:.4g}"),
            ("window, simulated s", f"{r['simulated_s']:.4g}", f"{r['peer_simulated_s']:.4g}"),
            ("wall s", f"{r['wall_s']:.4g}", f"{r['peer_wall_s']:.4g}"),
            ("steps", f"{r['steps']}", f"{r['peer_steps']}"),
            ("mean step, s", f"{r['dt_s']:.3g}", f"{r['peer_dt_s']:.3g}"),
            ("Courant", f"{r['courant']:g}", f"{r['peer_courant']:g}"),
            ("inlet pressure, Pa", f"{r['pressure_drop_pa']:.5g}", f"{r['peer_pressure_drop_pa']:.5g}"),
            ("far-side floor pressure, Pa", f"{r['floor_pressure_pa']:.5g}", f"{r['peer_floor_pressure_pa']:.5g}")]
    w = max(len(a) for a, _, _ in rows) + 2
    lines = [f"{a:{w}s}{b:>14s}{c:>14s}" for a, b, c in rows]
    m = r["machine"]
    lines += [f"speed ratio (tuyere / pimpleFoam): {r['speed_ratio']:.3g}",
              f"{r['case']}, {r['cells']} cells; {m['cpu']}, {m['cpus']} CPUs, load {m['load_before_1_5_15']} before, "
              f"{m['load_1_5_15']} after; NUMBA_NUM_THREADS {m['numba_threads']}"]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = _Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="paper-slot", help="preset or case file [paper-slot]")
    ap.add_argument("--steps", type=int, default=200, help="tuyere's timed steps [200]")
    ap.add_argument("--bed-height", type=float, default=3.5, help="top of the frozen bed (ε 0.4), m [3.5]")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a case key (repeatable)")
    ap.add_argument("--keep", type=Path, help="write and keep the OpenFOAM case here (a new folder)")
    ap.add_argument("--json", action="store_true", help="one JSON object")
    a = ap.parse_args(argv)
    if a.steps < 1:
        ap.error(f"--steps {a.steps}: a positive count expected")
    if a.keep is not None and a.keep.exists():
        ap.error(f"--keep {a.keep}: exists; a new folder expected")
    missing = openfoam.missing_programs()
    if missing:
        ap.error(f"OpenFOAM: {', '.join(missing)} not found on PATH (Debian: apt-get install openfoam)")
    try:
        r = bench(a.case, a.steps, a.bed_height, a.overrides, a.keep)
    except TuyereError as err:
        print(f"error: {err}", file=sys.stderr)
        return err.exit_code
    print(json.dumps(r) if a.json else report(r))
    return 0


if __name__ == "__main__":
    sys.exit(main())
