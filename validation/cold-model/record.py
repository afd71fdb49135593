"""Add a finished cold-model run to the record's list of bead models (issue 25, step 3).

Usage: python validation/cold-model/record.py RUN_DIR --label TEXT [--note TEXT] [--record FILE] [--replace]

Reads RUN_DIR's case.toml, summary.json and morphology (`tuyere.report.table.row_for_run`) and appends one
entry to the list "beads" of the record (default docs/validation/cold-model.json), which keeps its
top-level sphere entry as it is: the shape (template, aspect), the contact's rolling friction, the
cohesion law and its value with the Bond number it gives (`tuyere.particles.cohesion.bond_number`), the
blast, the void at P > 50 % with its 95 % intervals, h/d, the window, the blast's wall time, the bed's
median pressure drop over the window, the commit that ran it (summary.json's provenance) and the machine. An entry of the same label is refused unless
--replace.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from tuyere.case import load_case
from tuyere.particles.cohesion import bond_number
from tuyere.report.paper import PAPER_VALUES
from tuyere.report.table import row_for_run

RECORD = Path(__file__).resolve().parents[2] / "docs" / "validation" / "cold-model.json"
EXPERIMENT = PAPER_VALUES["cold-model"][56.6]  # Table A2's void, at any flow tried


def entry(run: Path, label: str, note: str) -> dict:
    case = load_case(str(run / "case.toml"), force=True)
    summary = json.loads((run / "summary.json").read_text())
    if summary.get("stage") != "done":
        raise SystemExit(f"error: {run}: a finished run expected (stage {summary.get('stage')!r})")
    row = row_for_run(run, case.blast.velocity, case_name="cold-model")
    c = case.contact
    d, h = row["void_depth_mm_p50"], row["void_height_mm_p50"]
    t0, t1 = case.morphology.window
    dp = [p for t, p in summary.get("bed_pressure_drop_pa", []) if t0 <= t <= t1]
    made = summary.get("provenance", {}).get("commit")  # the code that ran it; else the code recording it
    commit = made[:7] + ("+dirty" if made.endswith("+dirty") else "") if made else subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=Path(__file__).parent).stdout.strip()
    return {
        "label": label,
        "shape": case.particles.shape,
        "aspect": getattr(case.particles, "aspect", None),
        "rolling_friction": c.rolling_friction,
        "cohesion": c.cohesion,
        "surface_energy_j_m2": c.surface_energy if c.cohesion == "jkr" else None,
        "cohesion_energy_density_j_m3": c.cohesion_energy_density if c.cohesion == "sjkr" else None,
        "bond_number": None if c.cohesion == "none" else float(bond_number(case)),
        "blast_velocity_m_s": case.blast.velocity,
        "void_depth_mm_p50": d,
        "void_height_mm_p50": h,
        "h_over_d_p50": row["h_over_d_p50"],
        "void_area_mm2_p50": row["void_area_mm2_p50"],
        "void_depth_mm_p50_ci95": [row.get("void_depth_mm_ci95_low"), row.get("void_depth_mm_ci95_high")],
        "void_height_mm_p50_ci95": [row.get("void_height_mm_ci95_low"), row.get("void_height_mm_ci95_high")],
        "depth_vs_experiment_pct": None if d is None else 100 * (d / EXPERIMENT["depth_mm"] - 1),
        "height_vs_experiment_pct": None if h is None else 100 * (h / EXPERIMENT["height_mm"] - 1),
        "window_s": list(case.morphology.window),
        "blast_s": case.time.end,
        "bed_pressure_drop_median_pa": float(np.median(dp)) if len(dp) else None,
        "blast_wall_time_s": summary.get("blast_wall_time_s"),
        "particles": summary.get("particles"),
        "run": str(run),
        "commit": commit,
        "bed_seed": case.particles.seed,
        "machine": (f"{summary['provenance']['machine']['cpu']}, {summary['provenance']['machine']['cores']} cores "
                    "(the run's provenance); one numba thread, beside other runs" if summary.get("provenance")
                    else "2-core AMD EPYC VM (KVM), one numba thread, beside other runs"),
        "note": note,
    }


def main(argv: list[str]) -> int:
    run = Path(argv[0])
    label = argv[argv.index("--label") + 1]
    note = argv[argv.index("--note") + 1] if "--note" in argv else ""
    path = Path(argv[argv.index("--record") + 1]) if "--record" in argv else RECORD
    record = json.loads(path.read_text())
    beads = record.setdefault("beads", [])
    if any(b["label"] == label for b in beads):
        if "--replace" not in argv:
            print(f"error: {path}: an entry labelled {label!r} exists (--replace to overwrite it)", file=sys.stderr)
            return 2
        beads[:] = [b for b in beads if b["label"] != label]
    beads.append(entry(run, label, note))
    path.write_text(json.dumps(record, indent=1) + "\n")
    print(json.dumps(beads[-1], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
