"""The void's spread from the bed itself (issue 25, step 4): one cold-model run repeated on other bed seeds.

Usage: python validation/cold-model/seeds.py RUN_DIR [RUN_DIR ...]

Each RUN_DIR is the same run (the same case and overrides) on a bed settled from another
``particles.seed``. Prints, per run, its seed, the void at P > 50 % with its 95 % interval (the frames'
block bootstrap and the method's own error: `summary.json`'s ``*_ci95``), and over the runs the mean, the
sample standard deviation and the range of depth and height, beside the mean half-width of the runs'
own intervals: the seeds' spread is the part of the uncertainty that the bootstrap over one run's frames
cannot see.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from tuyere.case import load_case


def main(argv: list[str]) -> None:
    rows = []
    for run in map(Path, argv):
        s = json.loads((run / "summary.json").read_text())
        seed = load_case(str(run / "case.toml"), force=True).particles.seed
        rows.append((seed, s.get("void_depth_mm_p50"), s.get("void_height_mm_p50"),
                     s.get("void_depth_mm_ci95"), s.get("void_height_mm_ci95")))
    print("| bed seed | depth P > 50 % (95 % interval), mm | height (95 % interval), mm |\n| --- | --- | --- |")
    for seed, d, h, dci, hci in rows:
        fmt = lambda v, ci: "none" if v is None else (f"{v:.1f}" + (f" [{ci[0]:.1f}, {ci[1]:.1f}]" if ci else ""))
        print(f"| {seed} | {fmt(d, dci)} | {fmt(h, hci)} |")
    for k, name in ((1, "depth"), (2, "height")):
        v = np.array([r[k] or 0.0 for r in rows], float)
        half = [0.5 * (r[k + 2][1] - r[k + 2][0]) for r in rows if r[k + 2]]
        print(f"{name}: mean {v.mean():.1f} mm, s.d. over the seeds {v.std(ddof=1):.1f} mm, range "
              f"{v.min():.1f}-{v.max():.1f} mm; the runs' own 95 % intervals, mean half-width "
              f"{np.mean(half) if half else float('nan'):.1f} mm")


if __name__ == "__main__":
    main(sys.argv[1:])
