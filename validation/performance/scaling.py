"""How the DEM's cost and memory grow with the bed (issue 17; docs/performance.md).

The settled paper-slot bed (29 000 spheres in a 2.6 m slot) is cut to a
third of its width, or laid side by side k times in a slot k times as wide,
so that every size is the same packing (no new settle): 10 k, 30 k, 100 k and
300 k spheres. Each size runs in its own process, which reports
``tuyere.particles.bench.bench_dem`` (particle-steps per second over the
timed steps) and its peak resident memory (VmHWM, MiB).

    python validation/performance/scaling.py --out scaling.jsonl          # all sizes
    python validation/performance/scaling.py --one 100000                 # one size, JSON on stdout
    python validation/performance/scaling.py --plot scaling.jsonl --figure docs/figures/performance/dem-scaling.png
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

SIZES = (10_000, 30_000, 100_000, 300_000)


def peak_rss_mib() -> float:
    """This process's peak resident set size (VmHWM), MiB (Linux)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def _tile_state(bed, k: int, length: float):
    """``bed`` laid side by side ``k`` times in x, with each copy's contacts and
    their tangential springs (no contacts across the seams, where the copies had walls)."""
    import numpy as np
    from dataclasses import fields, replace

    n, m = bed.count, bed.n_pairs
    shift = np.repeat(np.arange(k), n)
    out = {}
    for f in fields(bed):
        v = getattr(bed, f.name)
        if f.name in ("position", "reference_position"):
            out[f.name] = np.tile(v, (k, 1)) + np.column_stack([shift * length, 0 * shift, 0 * shift])
        elif f.name == "ids":
            out[f.name] = np.tile(v, k) + shift * n
        elif f.name == "offsets":
            out[f.name] = np.concatenate([v[:-1] + i * m for i in range(k)] + [[k * m]]).astype(v.dtype)
        elif f.name == "neighbours":
            out[f.name] = np.concatenate([v[:m] + i * n for i in range(k)]).astype(v.dtype)
        elif f.name == "shear":
            out[f.name] = np.tile(v[:m], (k, 1))
        elif isinstance(v, np.ndarray) and v.shape[:1] == (n,):
            out[f.name] = np.tile(v, (k,) + (1,) * (v.ndim - 1))
    return _stale(replace(bed, **out))


def _stale(state):
    """``state`` with its list marked stale: the first step rebuilds it (new
    force chunks for the new count), carrying the springs over."""
    state.reference_position[:, 0] += 1.0
    return state


def _cut_state(bed, width: float):
    """The spheres of ``bed`` that lie wholly at x < ``width``, with the contacts among them."""
    import numpy as np
    from dataclasses import fields, replace

    n = bed.count
    keep = bed.position[:, 0] + bed.radius < width
    new_index = np.cumsum(keep) - 1
    rows = np.repeat(np.arange(n), np.diff(bed.offsets))
    nbr = bed.neighbours[:bed.n_pairs]
    pair = keep[rows] & keep[nbr]
    out = {}
    for f in fields(bed):
        v = getattr(bed, f.name)
        if f.name == "ids":
            out[f.name] = np.argsort(np.argsort(v[keep])).astype(v.dtype)
        elif f.name == "offsets":
            counts = np.bincount(rows[pair], minlength=n)[keep]
            out[f.name] = np.concatenate([[0], np.cumsum(counts)]).astype(v.dtype)
        elif f.name == "neighbours":
            out[f.name] = new_index[nbr[pair]].astype(v.dtype)
        elif f.name == "shear":
            out[f.name] = v[:bed.n_pairs][pair]
        elif isinstance(v, np.ndarray) and v.shape[:1] == (n,):
            out[f.name] = v[keep]
    return _stale(replace(bed, **out))


def tiled_bed(target: int):
    """The settled paper-slot bed cut or tiled in x to about ``target`` spheres,
    its contact history kept, and the case of that slot."""
    from tuyere import runner
    from tuyere.case import load_case

    case = load_case("paper-slot")
    bed = runner.cached_settled_bed(case, quiet=True)
    length, n = case.domain.length, bed.count
    if target < n:
        tiles = target / n
        state = _cut_state(bed, length * tiles)
    else:
        tiles = float(round(target / n))
        state = _tile_state(bed, int(tiles), length)
    big = load_case("paper-slot", [f"domain.length={length * tiles!r}"])
    return big, state, tiles


def one(target: int, steps: int, relax: int) -> dict:
    """Bench one size in this process, after ``relax`` untimed steps.

    The seams of a tiled bed (and the cut's new wall) re-seat their spheres
    in the first steps; the relaxed state is what is timed, as a settled bed
    is in ``tuyere bench dem``."""
    from tuyere.machine import machine_info
    from tuyere.particles.bench import bench_dem
    from tuyere.particles.system import DEMSystem

    case, state, tiles = tiled_bed(target)
    DEMSystem.from_case(case, case.dem.step).step(state, relax)
    result = bench_dem(case, steps=steps, settled_state=state)
    return {"target": target, "slot_widths": tiles, **result, "peak_rss_mib": peak_rss_mib(),
            "machine": machine_info()}


def plot(rows, figure: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = [r["particles"] for r in rows]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    ax[0].semilogx(n, [r["particle_steps_per_s"] / 1e6 for r in rows], "o-")
    ax[0].set(xlabel="spheres", ylabel="DEM rate, 10$^6$ particle-steps/s", ylim=(0, None))
    ax[1].loglog(n, [r["peak_rss_mib"] for r in rows], "o-")
    ax[1].set(xlabel="spheres", ylabel="peak memory, MiB")
    machine = rows[0].get("machine", {})
    fig.suptitle(f"tuyere bench dem on tiled paper-slot beds, {rows[0]['threads']} threads, "
                 f"{machine.get('cpu', '')}", fontsize=9)
    figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure, dpi=120)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--one", type=int, help="bench one size in this process and print its JSON")
    ap.add_argument("--steps", type=int, default=300, help="timed DEM steps per size [300]")
    ap.add_argument("--relax", type=int, default=200, help="untimed steps before timing [200]")
    ap.add_argument("--sizes", default=",".join(map(str, SIZES)), help="comma-separated sizes")
    ap.add_argument("--out", type=Path, help="JSON lines, one per size (refused if it exists)")
    ap.add_argument("--plot", type=Path, help="JSON lines to plot")
    ap.add_argument("--figure", type=Path, default=Path("dem-scaling.png"))
    a = ap.parse_args(argv)
    if a.one:
        print(json.dumps(one(a.one, a.steps, a.relax)))
        return 0
    if a.plot:
        rows = [json.loads(line) for line in a.plot.read_text().splitlines() if line.strip()]
        plot(rows, a.figure)
        print(f"written: {a.figure}")
        return 0
    if a.out is None or a.out.exists():
        print("--out: a new file expected", file=sys.stderr)
        return 2
    for size in (int(s) for s in a.sizes.split(",")):
        line = subprocess.run([sys.executable, __file__, "--one", str(size), "--steps", str(a.steps),
                               "--relax", str(a.relax)],
                              check=True, capture_output=True, text=True, env=os.environ).stdout.strip()
        with a.out.open("a") as f:
            f.write(line + "\n")
        r = json.loads(line)
        print(f"{r['particles']:>8d} spheres  {r['particle_steps_per_s'] / 1e6:6.2f}e6 particle-steps/s  "
              f"{r['wall_s']:7.1f} s  peak {r['peak_rss_mib']:7.0f} MiB", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
