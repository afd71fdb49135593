"""tuyere beside LIGGGHTS 3.8 on the hopper: the settled bed of D = 5 d, 1000 steps on bin + plug, then
1000 steps with the orifice open, each code on one thread / one rank, one after the other.

    python bench.py [--work DIR] [--repeat 2]

LIGGGHTS: run.py's in.hopper from a bed.restart written from liggghts/bed.dump.gz (the beads at rest, no
springs, as tuyere starts), its "Loop time" of each run. tuyere: tuyere_hopper's bin, beads and law, the
wall time of each `DEMSystem.step(state, 1000)` after a first build (the kernels compiled or cached).
No bead reaches the box floor (20 mm down) within 50 ms of opening, so neither code drops any.
-> "speed" in tuyere-results.json.
"""
import argparse
import gzip
import json
import os
import re
import shutil
import subprocess
import time

import numba
import numpy as np

import tuyere_hopper as hop

run = hop.run
RESTART = """include params.in
atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
soft_particles yes
processors 1 1 1
read_data bed.data
write_restart bed.restart
"""


def liggghts(work):
    """Loop times (s) of in.hopper's re-seat and of its first 1000 steps open."""
    os.makedirs(work, exist_ok=True)
    run.meshes(5 * run.d, work)
    with gzip.open(os.path.join(hop.HERE, "liggghts", "bed.dump.gz"), "rt") as f:
        a = np.loadtxt(f, skiprows=9)
    p = run.params("bin.stl", "plug.stl")
    box = {k: float(re.search(rf"variable {k} equal (\S+)", p).group(1)) for k in ("xlo", "xhi", "zlo", "zhi")}
    with open(os.path.join(work, "bed.data"), "w") as f:
        f.write(f"LIGGGHTS data: bed.dump.gz\n\n{len(a)} atoms\n2 atom types\n"
                f"{box['xlo']} {box['xhi']} xlo xhi\n{box['xlo']} {box['xhi']} ylo yhi\n"
                f"{box['zlo']} {box['zhi']} zlo zhi\n\nAtoms\n\n")
        for i, x, y, z, r in a:
            f.write(f"{int(i)} 1 {2 * r!r} {run.MAT['rho']!r} {x!r} {y!r} {z!r}\n")
    open(os.path.join(work, "params.in"), "w").write(p)
    open(os.path.join(work, "in.restart"), "w").write(RESTART)
    subprocess.run(["liggghts", "-in", "in.restart", "-nocite", "-log", "log.restart"], cwd=work, check=True,
                   stdout=subprocess.DEVNULL)
    open(os.path.join(work, "params.in"), "w").write(run.params(
        "bin.stl", "plug.stl", reseat=1000, every=run.EVERY, chunk=1000, chunks=1, n_stop=0))
    for deck in ("in.hopper", "in.common"):
        shutil.copy(os.path.join(hop.HERE, "liggghts", deck), work)
    subprocess.run(["liggghts", "-in", "in.hopper", "-nocite", "-log", "log.hopper"], cwd=work, check=True,
                   stdout=subprocess.DEVNULL)
    loops = re.findall(r"Loop time of (\S+) on 1 procs for 1000 steps", open(os.path.join(work, "log.hopper")).read())
    return [float(x) for x in loops[:2]]


def tuyere(work):
    """Wall times (s) of 1000 steps on bin + plug, then 1000 steps open."""
    bin_, plug = hop.meshes(5 * run.d, work)
    closed = hop.system((bin_, plug))
    s = hop.bed(closed)
    closed.prepare(s)
    t0 = time.perf_counter()
    closed.step(s, 1000)
    t1 = time.perf_counter()
    opened = hop.system((bin_,))
    s.mesh_contacts, s.list_built = None, False
    opened.prepare(s)
    t2 = time.perf_counter()
    opened.step(s, 1000)
    return [t1 - t0, time.perf_counter() - t2]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", default=os.path.join(hop.HERE, "runs", "bench"))
    ap.add_argument("--repeat", type=int, default=2)
    a = ap.parse_args()
    times = {"liggghts": [], "tuyere": []}
    for _ in range(a.repeat):
        times["liggghts"].append(liggghts(a.work))
        times["tuyere"].append(tuyere(a.work))
        print(times, flush=True)
    best = {k: np.min(np.array(v), axis=0).tolist() for k, v in times.items()}
    speed = dict(steps=[1000, 1000], phases=["bin + plug", "open"], particles=run.COUNT, wall_s=times,
                 best_particle_steps_per_s={k: [run.COUNT * 1000 / t for t in v] for k, v in best.items()},
                 tuyere_over_liggghts_time=[t / lt for t, lt in zip(best["tuyere"], best["liggghts"])],
                 threads=numba.get_num_threads(), ranks=1,
                 machine=subprocess.run("lscpu | grep 'Model name'", shell=True, capture_output=True,
                                        text=True).stdout.split(":")[-1].strip())
    path = os.path.join(hop.HERE, "tuyere-results.json")
    out = json.load(open(path)) if os.path.exists(path) else {}
    out["speed"] = speed
    json.dump(out, open(path, "w"), indent=1)
    print(json.dumps(speed, indent=1))


if __name__ == "__main__":
    main()
