"""tuyere's side of the hopper check: LIGGGHTS's bin, beads and contact law, the discharge rate at each D.

    python tuyere_hopper.py [--ratios 5 7 9] [--work DIR] [--json] [--bench STEPS]

For each D = ratio * d: geometry.py's bin and plug STLs of that D, read with `MeshWall.from_stl` and turned
into tuyere's frame (y up: LIGGGHTS (x, y, z) -> (x, z, -y), a proper rotation, then shifted into the
domain); the 16 000 beads of liggghts/bed.dump.gz mapped alike, at rest; 1000 steps to re-seat on bin +
plug (as in.hopper); the plug dropped (a system of the bin alone, the bead-mesh springs restarting, as
LIGGGHTS's redefined wall fix); then every 100 steps (5 ms) the beads with centres above the floor are
counted and those 20 mm below it (LIGGGHTS's box floor) removed with `ParticleState.changed`. A DEM-only
loop over `DEMSystem.step`: tuyere's `[flow]` discharge acts in blasts only. The rate is run.py's own
fit (`run.rate`) -> tuyere-results.json (with ``--json``; the runs in --work). ``--bench N``: N steps of
the re-seated D = 5 d bed, timed, nothing else.
"""
import argparse
import dataclasses
import gzip
import json
import math
import os
import subprocess
import sys
import time

import numba
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import geometry  # noqa: E402
import run  # noqa: E402  (the case's values and the rate fit)

from tuyere.particles import DEMSystem  # noqa: E402
from tuyere.particles.mesh import MeshWall  # noqa: E402

#: LIGGGHTS (x, y, z) -> tuyere's frame: x, y = z (up), z = -y; then the shift into the domain
ROTATION = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
SHIFT = np.array([0.05, 0.03, 0.055])          # bin axis at x = 0.05, z = 0.055; floor at y = 0.03
LO, HI = (0.0, 0.0, 0.0), (0.1, 0.2, 0.11)     # z period 0.11 m: 14 mm (4.7 d) more than the bin
FLOOR = SHIFT[1]
DROP = FLOOR - 0.02                             # LIGGGHTS's box floor, 20 mm below the bin's
RESEAT = 1000


def to_tuyere(points):
    return np.asarray(points) @ ROTATION.T + SHIFT


def meshes(D, work, W=run.W_BIN, H=run.H_BIN):
    """The bin (diameter W, height H) and the plug of orifice D (geometry.py's STLs in `work`), in tuyere's frame."""
    b, p = geometry.build(D, W, H, run.N_SEG)
    out = []
    for name, m in (("bin", b), ("plug", p)):
        path = os.path.join(work, f"{name}.stl")
        m.export(path, file_type="stl_ascii")
        w = MeshWall.from_stl(name, path, friction=run.MAT["mu"])
        w = dataclasses.replace(w, vertices=to_tuyere(w.vertices))
        out.append(w)
    return out


def system(walls):
    mat = run.MAT
    return DEMSystem.create(run.DT, lo=LO, hi=HI, radius_max=run.d / 2, shear_modulus=mat["E"] / (2 * (1 + mat["nu"])),
                            poisson_ratio=mat["nu"], restitution=mat["e"], friction=mat["mu"], skin=5e-4,
                            gravity=(0.0, -run.g, 0.0), meshes=walls)


def bed(sys_):
    """The settled LIGGGHTS bed (id x y z radius), at rest, in tuyere's frame."""
    with gzip.open(os.path.join(HERE, "liggghts", "bed.dump.gz"), "rt") as f:
        a = np.loadtxt(f, skiprows=9)
    a = a[np.argsort(a[:, 0])]
    return sys_.new_state(to_tuyere(a[:, 1:4]), a[:, 4], run.MAT["rho"])


def reseated(ratio, work):
    """The bed after RESEAT steps on bin + plug of D = ratio d; the walls' vertical load over m g then."""
    bin_, plug = meshes(ratio * run.d, work)
    closed = system((bin_, plug))
    s = bed(closed)
    closed.step(s, RESEAT)
    loads = closed.wall_forces(s)
    carried = -(loads["bin"][1] + loads["plug"][1]) / (s.mass.sum() * run.g)
    return s, bin_, carried


def discharge(ratio, work):
    """One D: the series (t, beads in the bin) in work/D<ratio>d/discharge.txt; the run's figures."""
    w = os.path.join(work, f"D{ratio}d")
    os.makedirs(w, exist_ok=True)
    t0 = time.time()
    s, bin_, carried = reseated(ratio, w)
    opened = system((bin_,))
    s.mesh_contacts, s.list_built = None, False  # the plug gone: the bead-mesh springs restart (as LIGGGHTS)
    t_open, steps = s.time, int(round(run.T_MAX[ratio] / run.DT))
    rows, particle_steps = [], run.COUNT * RESEAT
    t1 = time.time()
    for k in range(steps // run.EVERY):
        particle_steps += s.count * run.EVERY
        opened.step(s, run.EVERY)
        inside = int(np.count_nonzero(s.position[:, 1] > FLOOR))
        rows.append((round(s.time - t_open, 6), inside))
        if k % 20 == 19:
            print(f"  t = {rows[-1][0]:.3f} s: {inside} beads in the bin, {time.time() - t1:.0f} s", flush=True)
        out = s.position[:, 1] < DROP
        if out.any():
            s = s.changed(~out, opened.new_state(np.zeros((0, 3)), run.d / 2, run.MAT["rho"],
                                                 chunks=s.chunk.shape[0] - 1))
        if inside < 0.2 * run.COUNT:
            break
    wall = time.time() - t0
    np.savetxt(os.path.join(w, "discharge.txt"), rows, fmt=["%.4f", "%d"], header="t[s] beads_in_bin")
    res = dict(wall_time_s=wall, discharge_wall_time_s=time.time() - t1, particle_steps=particle_steps,
               particle_steps_per_s=particle_steps / wall, load_over_weight_before_opening=float(carried),
               triangles=len(bin_.triangles), builds=s.builds)
    json.dump(res, open(os.path.join(w, "run.json"), "w"))
    print(f"D = {ratio} d: {wall:.0f} s, loads/mg before opening {carried:.4f}, "
          f"{particle_steps / wall / 1e6:.2f} M particle-steps/s", flush=True)
    return res


def bench(steps, work):
    """Wall time of `steps` steps of the re-seated bed of D = 5 d (the plug in), one call."""
    s, bin_, _ = reseated(5, work)
    sys_ = system((bin_,))
    s.mesh_contacts, s.list_built = None, False
    sys_.prepare(s)
    t0 = time.perf_counter()
    sys_.step(s, steps)
    wall = time.perf_counter() - t0
    print(json.dumps(dict(steps=steps, particles=s.count, wall_s=wall, particle_steps_per_s=s.count * steps / wall,
                          threads=numba.get_num_threads())))


def fits(rows, rho_b):
    """Beverloo: the exponent with k = 1.5 fixed (log-log), and C, k free with n = 2.5 (W^(2/5) linear in D)."""
    k = run.BEVERLOO["k"]
    D = np.array([r["D_m"] for r in rows])
    W = np.array([r["W"] for r in rows])
    n = np.polyfit(np.log(D - k * run.d), np.log(W), 1)[0]
    sl, ic = np.polyfit(D, W ** 0.4, 1)
    return dict(exponent_k_fixed=float(n), C_k_free=float(sl ** 2.5 / (rho_b * math.sqrt(run.g))),
                k_free=float(-ic / sl / run.d))


def report(ratios, work):
    lig = json.load(open(os.path.join(HERE, "liggghts-results.json")))
    ref = {r["D_over_d"]: r for r in lig["results"]}
    rho_b = lig["bed"]["rho_b"]
    rows = []
    for q in ratios:
        w = os.path.join(work, f"D{q}d")
        r = run.rate(os.path.join(w, "discharge.txt"))
        r.update(json.load(open(os.path.join(w, "run.json"))))
        wb = run.BEVERLOO["C"] * rho_b * math.sqrt(run.g) * (q * run.d - run.BEVERLOO["k"] * run.d) ** 2.5
        # LIGGGHTS's particle-steps from its series of beads (every 10 ms = 200 steps) and the re-seat
        lig_steps = run.COUNT * RESEAT + 200 * sum(ref[q]["series_beads_in_bin"])
        rows.append(dict(D_over_d=q, D_m=q * run.d, W_liggghts=ref[q]["W"], ratio_to_liggghts=r["W"] / ref[q]["W"],
                         W_beverloo=wb, ratio_to_beverloo=r["W"] / wb, liggghts_wall_time_s=ref[q]["wall_time_s"],
                         liggghts_particle_steps_per_s=lig_steps / ref[q]["wall_time_s"], **r))
    sh = lambda c: subprocess.run(c, shell=True, capture_output=True, text=True, cwd=HERE).stdout.strip()
    out = dict(case="liggghts-results.json's case: the same STLs, beads (bed.dump.gz), law and dt", count=run.COUNT,
               rho_b_liggghts_core=rho_b, results=rows, fits=fits(rows, rho_b) if len(rows) > 2 else None,
               fits_liggghts_same_ratios=fits([dict(D_m=r["D_m"], W=r["W_liggghts"]) for r in rows], rho_b)
               if len(rows) > 2 else None,
               machine=sh("lscpu | grep 'Model name'").split(":")[-1].strip(), threads=numba.get_num_threads(),
               commit=sh("git rev-parse --short HEAD"),
               loop="DEM-only Python loop over DEMSystem.step (the [flow] discharge acts in blasts only)")
    json.dump(out, open(os.path.join(HERE, "tuyere-results.json"), "w"), indent=1)
    print("| D/d | D (mm) | W tuyere (g/s) | W LIGGGHTS (g/s) | tuyere / LIGGGHTS | tuyere / Beverloo | sub-window rates"
          " (g/s) | wall time (s) | M particle-steps/s |")
    for r in rows:
        sub = " ".join(f"{x * 1e3:.1f}" for x in r["W_subwindows"])
        print(f"| {r['D_over_d']} | {r['D_m'] * 1e3:.1f} | {r['W'] * 1e3:.1f} ± {r['W_subwindow_stderr'] * 1e3:.1f} | "
              f"{r['W_liggghts'] * 1e3:.1f} | {r['ratio_to_liggghts']:.3f} | {r['ratio_to_beverloo']:.3f} | {sub} | "
              f"{r['wall_time_s']:.0f} | {r['particle_steps_per_s'] / 1e6:.2f} |")
    print(out["fits"], out["fits_liggghts_same_ratios"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ratios", type=int, nargs="+", default=[5, 7, 9], help="D/d values")
    ap.add_argument("--work", default=os.path.join(HERE, "runs", "tuyere"))
    ap.add_argument("--json", action="store_true", help="only the fits of the runs in --work -> tuyere-results.json")
    ap.add_argument("--bench", type=int, default=0, help="time this many steps of the re-seated bed")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    if a.bench:
        return bench(a.bench, a.work)
    if not a.json:
        for q in a.ratios:
            discharge(q, a.work)
    report(a.ratios, a.work)


if __name__ == "__main__":
    main()
