"""How the coupled cost grows with the gas grid (issue 17; docs/performance.md).

`tuyere bench coupled` on the paper-slot bed (29 000 spheres, 232 m/s from
the settled bed) with gas grids from 4 k to 32 k cells, each in its own
process; every grid makes up the tuyere's opening in whole cells (the grid's
own check) and none is finer than the spheres (cells finer than the 40 mm
spheres diverge inside the bed, docs/gas.md). One JSON line a grid, with
``wall_s_per_simulated_s`` added.

    python validation/performance/cells.py --out cells.jsonl
    python validation/performance/cells.py --plot cells.jsonl --figure docs/figures/performance/coupled-cells.png
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

GRIDS = ((30, 68, 2), (30, 68, 4), (59, 135, 2), (45, 135, 4), (59, 135, 4))


def bench(cells, simulated: float) -> dict:
    """One `tuyere bench coupled --json` run on paper-slot with ``gas.cells = cells``."""
    cmd = [sys.executable, "-m", "tuyere", "bench", "coupled", "--case", "paper-slot", "--json",
           "--simulated", str(simulated), "--set", f"gas.cells=[{','.join(map(str, cells))}]"]
    out = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    out["wall_s_per_simulated_s"] = out["wall_s"] / out["simulated_s"]
    return out


def plot(rows, figure: Path) -> None:
    import matplotlib.pyplot as plt

    rows = sorted(rows, key=lambda r: r["cells"])
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot([r["cells"] for r in rows], [r["wall_s_per_simulated_s"] for r in rows], "o-")
    ax.set_xlabel("gas cells")
    ax.set_ylabel("wall s per simulated s")
    ax.set_title(f"coupled paper-slot, {rows[0]['particles']} spheres", fontsize=9)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure, dpi=150)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="append one JSON line per grid here")
    ap.add_argument("--simulated", type=float, default=0.05, help="simulated seconds timed per grid")
    ap.add_argument("--plot", type=Path, help="a JSON-lines file to plot instead of running")
    ap.add_argument("--figure", type=Path, default=Path("coupled-cells.png"))
    args = ap.parse_args(argv)
    if args.plot:
        plot([json.loads(x) for x in args.plot.read_text().splitlines() if x.strip()], args.figure)
        return
    for cells in GRIDS:
        row = bench(cells, args.simulated)
        line = json.dumps(row)
        print(line, flush=True)
        if args.out:
            with args.out.open("a") as f:
                f.write(line + "\n")


if __name__ == "__main__":
    main()
