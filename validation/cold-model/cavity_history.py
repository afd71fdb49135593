"""How a void cut out of the bed (`carve_void.py`) evolves: its open area, height and mouth, frame by frame.

Usage: python validation/cold-model/cavity_history.py RUN_DIR [RUN_DIR ...] [--every K]

For each particle snapshot (every K-th, default 5): the solid fraction in 7 mm x-y bins (two beads)
over the whole thickness (`solid_fraction_map.snapshot_solid_fraction`), 0-150 mm beyond the tuyere's tip and 0-300 mm up; the open bins are those
below 0.2 (the packed bed reads ~0.56). Printed: the open area (mm^2), the mean height of the open
bins above the tuyere's axis (mm), and the open area within 20 mm of the axis in height (the mouth,
mm^2). A void held at the mouth keeps its mouth area; a rising bubble loses it while its mean height
climbs. Only bins whose top lies at least two bins (four beads) under the frame's bed surface count
(`tuyere.demo.surface_height`): the free board over a bed lower than 300 mm is not a void.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from tuyere.case import load_case
from tuyere.demo import surface_height
from tuyere.io.rundir import RunDir
from tuyere.io.snapshots import list_snapshots, read_particle_snapshot

sys.path.insert(0, str(Path(__file__).parent))
from solid_fraction_map import snapshot_solid_fraction

BIN = 0.007  # m
OPEN = 0.2


def history(run: Path, every: int):
    """Rows (time s, open area mm^2, mean open height above the axis mm, mouth area mm^2)."""
    case = load_case(RunDir(run).case_file, force=True)
    tip, axis = case.tuyere.protrusion, case.tuyere.axis_height
    xe = np.arange(tip, tip + 0.15 + BIN / 2, BIN)
    ye = np.arange(0.0, 0.3 + BIN / 2, BIN)
    yc = 0.5 * (ye[1:] + ye[:-1]) - axis
    cell = BIN * BIN * 1e6  # mm^2
    rows = []
    for path in list_snapshots(run)[::every]:
        snap = read_particle_snapshot(path)
        under = ye[1:] <= surface_height(snap["position"], snap["radius"], case) - 2 * BIN  # (ny,) under the surface
        open_ = (snapshot_solid_fraction(snap, xe, ye, case.domain.thickness) < OPEN) & under[None, :]
        heights = np.broadcast_to(yc, open_.shape)[open_] * 1e3
        mouth = open_[:, np.abs(yc) <= 0.02].sum() * cell
        rows.append((snap["time"], open_.sum() * cell, heights.mean() if heights.size else np.nan, mouth))
    return rows


def main(argv: list[str]) -> None:
    every = int(argv[argv.index("--every") + 1]) if "--every" in argv else 5
    runs = [a for i, a in enumerate(argv) if a != "--every" and (i == 0 or argv[i - 1] != "--every")]
    for run in runs:
        print(f"{run}\n| t (s) | open area (mm²) | its mean height above the axis (mm) | at the mouth (mm²) |\n"
              "| --- | --- | --- | --- |")
        for t, area, mean, mouth in history(Path(run), every):
            print(f"| {t:.2f} | {area:.0f} | {mean:.0f} | {mouth:.0f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
