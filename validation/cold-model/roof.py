"""The roof test: does a bed hold the experiment's void with no gas? (issue 25, step 1)

Usage: python validation/cold-model/roof.py CASE BED.h5 OUT_DIR [--set KEY=VALUE ...] [--time T] [--resume | --as-is]

Cuts the measured void (105.1 x 120 mm, `carve_void.py`) out of the settled bed BED.h5 of CASE (a preset
or a calibrated case file), then steps the carved bed for T s (default 0.5) with no blast
(`blast.velocity=0`; the gas at rest is stepped once a frame), with the overrides given (e.g. a cohesion
law and its value: the bed settled without it, the roof test turns it on at the cut). Frames every 10 ms.
Prints, every 50 ms, the open area inside the cut (bins of two beads below a solid fraction of 0.2,
`cavity_history.py`), its share of the area at the first frame, its mean height above the tuyere axis and
the mouth's open area, and the verdict: the roof HOLDS if the open area at T keeps at least half of its
first frame's and the mouth stays open (at least a quarter of its first area), else it FALLS.
--resume continues a stopped test from OUT_DIR/run's last checkpoint (`tuyere run --resume`), or only
reads a finished one, and gives its verdict; --as-is gives the verdict of a stopped test at its last stored
frame without running it on (a roof already down, say), its ``time_s`` that frame's. Writes OUT_DIR/carved.h5, OUT_DIR/run (a run folder: snapshots, frames.png) and OUT_DIR/roof.json.
Cost: the DEM of the bed for T s (43 000 spheres: ~15 min of one core per 0.5 s, measured 2026-12-24).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from carve_void import carve, carved_state
from cavity_history import history

from tuyere.case import load_case
from tuyere.particles.checkpoint import load_state, save_state

VOID = (0.1051, 0.120, 0.010)  # depth, height, below the axis (m): Table A2's void, docs/validation.md


def verdict(rows) -> dict:
    """The roof holds if the open area at the end keeps at least half of the first frame's and the mouth at
    least a quarter of its own."""
    t, area, height, mouth = (np.array(c, float) for c in zip(*rows))
    kept, mouth_kept = area[-1] / area[0], mouth[-1] / max(mouth[0], 1e-9)
    return {"holds": bool(kept >= 0.5 and mouth_kept >= 0.25), "area_kept": float(kept),
            "mouth_kept": float(mouth_kept),
            "rows": [[float(a), float(b), float(c), float(d)] for a, b, c, d in zip(t, area, height, mouth)]}


def run_test(case_spec: str, out: Path, run: Path, n: int, end: float, sets: list[str]) -> None:
    """Steps the carved bed OUT/carved.h5 of N particles for END s with no blast into the run folder RUN."""
    args = [sys.executable, "-m", "tuyere", "run", case_spec, "--bed", str(out / "carved.h5"), "--out", str(run),
            "--quiet", "--force", "--set", f"particles.count={n}", "--set", "blast.velocity=0",
            "--set", f"time.end={end}", "--set", "time.frame_interval=0.01",
            "--set", f"time.checkpoint_interval={end / 5}", "--set", f"morphology.window=[{end / 2}, {end}]"]
    for s in sets:
        args += ["--set", s]
    subprocess.run(args, check=True)


def main(argv: list[str]) -> None:
    case_spec, bed, out = argv[0], argv[1], Path(argv[2])
    rest = argv[3:]
    end = float(rest[rest.index("--time") + 1]) if "--time" in rest else 0.5
    sets = [rest[i + 1] for i, a in enumerate(rest) if a == "--set"]
    out.mkdir(parents=True, exist_ok=True)
    case = load_case(case_spec, sets, force=True)
    state = load_state(bed)
    centres = state.position if state.bodies is None else state.bodies.position
    keep = carve(case, centres, *VOID)
    n = int(keep.sum())
    run = out / "run"
    if "--as-is" in rest:
        pass
    elif "--resume" in rest:
        if json.loads((run / "summary.json").read_text()).get("stage") != "done":
            subprocess.run([sys.executable, "-m", "tuyere", "run", "--resume", str(run), "--quiet"], check=True)
    else:
        save_state(out / "carved.h5", carved_state(case, state, keep))
        run_test(case_spec, out, run, n, end, sets)
    rows = history(run, every=5)
    end = rows[-1][0] if "--as-is" in rest else end
    result = {"case": case_spec, "bed": str(bed), "overrides": sets, "kept": n, "removed": int((~keep).sum()),
              "time_s": end, **verdict(rows)}
    (out / "roof.json").write_text(json.dumps(result, indent=1))
    for t, a, h, m in result["rows"]:
        print(f"t = {t:.3f} s: open {a:8.0f} mm2 ({a / result['rows'][0][1]:.2f}), mean height {h:6.1f} mm, "
              f"mouth {m:6.0f} mm2")
    print(f"{case_spec} {' '.join(sets)}: the roof {'HOLDS' if result['holds'] else 'FALLS'} "
          f"(open area kept {result['area_kept']:.2f}, mouth {result['mouth_kept']:.2f} after {end:g} s)")


if __name__ == "__main__":
    main(sys.argv[1:])
