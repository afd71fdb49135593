"""The README's two pictures of a run: one frame of the demo's movie and its gas-speed map (issue 28).

Usage: python validation/readme_figures.py DEMO_RUN [OUT_DIR]

DEMO_RUN is a finished `tuyere demo --out DEMO_RUN`; writes OUT_DIR (default docs/figures/run-page)
/movie-frame.png (the snapshot at t = 0.8 s, in the morphology window, with the void's P > 50 % boundary)
and /gas-speed.png (RUN/fields/speed.png), each scaled down and quantised to 128 colours to stay small.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from PIL import Image

from tuyere.fieldmaps import void_boundary
from tuyere.io.rundir import RunDir
from tuyere.io.snapshots import snapshot_times
from tuyere.movie import render_frames, snapshots_of

FRAME_TIME_S = 0.8


def small(image: Image.Image, scale: float) -> Image.Image:
    return image.convert("RGB").resize((int(image.width * scale), int(image.height * scale)),
                                       Image.LANCZOS).quantize(128)


def main(argv: list[str]) -> None:
    run = Path(argv[0])
    out = Path(argv[1]) if len(argv) > 1 else Path("docs/figures/run-page")
    out.mkdir(parents=True, exist_ok=True)
    paths = snapshots_of(run)
    times = snapshot_times(paths)
    pick = min(range(len(paths)), key=lambda i: abs(times[i] - FRAME_TIME_S))
    with tempfile.TemporaryDirectory() as tmp:
        frame = render_frames(paths[pick:pick + 1], tmp, RunDir(run).case(), void=void_boundary(run),
                              vmax=None)[0]
        small(Image.open(frame), 0.75).save(out / "movie-frame.png", optimize=True)
    small(Image.open(run / "fields" / "speed.png"), 2 / 3).save(out / "gas-speed.png", optimize=True)
    print(out / "movie-frame.png", out / "gas-speed.png")


if __name__ == "__main__":
    main(sys.argv[1:])
