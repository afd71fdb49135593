#!/usr/bin/env python3
"""The white-probability maps of tuyere and DPMFoam side by side (docs/validation.md).

Each argument is LABEL=MORPHOLOGY_DIR (a ``tuyere morph`` output folder with
``probability.npz``); the maps are drawn in one row, x and y in mm from the
tuyere tip, with the P > 50 % contour.

    python validation/dpmfoam/figure.py "tuyere 21.8 m/s=runs/cut-B-218/morphology" \
        "DPMFoam 21.8 m/s=runs/dpm-886-218/tuyere/morphology" --out dpmfoam.png
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("maps", nargs="+", help="LABEL=MORPHOLOGY_DIR")
    ap.add_argument("--out", type=Path, required=True, help="PNG to write (refused if it exists)")
    a = ap.parse_args(argv)
    if a.out.exists():
        print(f"{a.out}: exists; choose a new file", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(a.maps), figsize=(2.6 * len(a.maps) + 1, 4.4), constrained_layout=True,
                             squeeze=False)
    for ax, item in zip(axes[0], a.maps):
        label, folder = item.split("=", 1)
        d = np.load(Path(folder) / "probability.npz")
        p = 100.0 * d["counts"] / max(int(d["n_frames"]), 1)
        s, (col, row) = float(d["mm_per_px"]), d["tip"]
        ny, nx = p.shape
        extent = [(0 - col) * s, (nx - col) * s, (row - ny) * s, row * s]
        im = ax.imshow(p, extent=extent, vmin=0, vmax=100, cmap="viridis")
        ax.contour(np.linspace(extent[0], extent[1], nx), np.linspace(extent[3], extent[2], ny), p, [50],
                   colors="w", linewidths=0.8)
        ax.set(title=f"{label}\n{int(d['n_frames'])} frames", xlabel="x from the tip (mm)")
    axes[0][0].set_ylabel("y from the tuyere axis (mm)")
    fig.colorbar(im, ax=axes[0].tolist(), label="white probability (%)", shrink=0.8)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print(f"written: {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
