"""The cold-model isolation table: `diagnose.py` on several runs, one markdown row each.

Usage: python validation/cold-model/table.py LABEL=RUN_DIR [LABEL=RUN_DIR ...] [--json FILE]

Columns: the void at P > 50 % (depth x height, mm), the median bed pressure drop
over the window, the share of the bed's weight on the front and back walls at
the end of the run, the gas's vertical force over the weight 25-75 mm above the
tuyere axis in the void's column and in the rest of the bed, and the share of the
gas crossing one void height above the axis inside the void's column. ``--json``
also writes every run's full diagnostics to FILE (a JSON list).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from diagnose import diagnose

HEADER = ("| run | void P > 50 % | bed Δp | front + back walls' share (end) | gas force / weight, 25–75 mm: "
          "column / rest | gas up the void's column |\n| --- | --- | --- | --- | --- | --- |")


def row(label: str, d: dict) -> str:
    """One markdown row of the table from a `diagnose` result."""
    depth, height = d["void_p50_mm"]
    end = d["wall_loads_end"]
    walls = f"{100 * (end['front'] + end['back']):.0f} %" if "front" in end else "—"
    band = d["gas_force_over_weight"]["25-75 mm"]
    return (f"| {label} | **{depth:.1f} × {height:.1f} mm** | {d['bed_pressure_drop_kPa']:.2f} kPa | {walls} | "
            f"{band['column']:.2f} / {band['rest']:.2f} | {d['gas_up_the_void_column']:.2f} |")


def main(argv: list[str]) -> None:
    out = None
    if "--json" in argv:
        k = argv.index("--json")
        out = Path(argv[k + 1])
        argv = argv[:k] + argv[k + 2:]
    results = []
    print(HEADER)
    for item in argv:
        label, _, run = item.partition("=")
        d = diagnose(Path(run))
        d["label"] = label
        results.append(d)
        print(row(label, d))
    if out:
        out.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
