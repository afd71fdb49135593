"""LIGGGHTS 3.8 hopper discharge at several orifice diameters, against Beverloo's law.

    python run.py [--stage fill|discharge|analyse|all] [--work DIR] [--ratios 5 6 7 8 9]

fill:      the closed bin (geometry.py's bin + plug) is filled with `count` glass beads (in.fill), settled,
           and its bulk density measured from the bead centres in a core of the bed -> bed.restart
           (and liggghts/bed.dump.gz: id x y z radius of the settled beads)
discharge: for each D = ratio * d: the bin and plug of that D, the plug removed (in.hopper); the beads left in
           the bin are logged every `every` steps
analyse:   discharge rate = -slope of the mass in the bin over [t_fit0, t_max] (a linear fit; the error
           from four sub-windows too), Beverloo's prediction, the exponent fit -> liggghts-results.json
Runs on one MPI rank (plain `liggghts`). Needs numpy and trimesh (geometry.py).
"""
import argparse
import gzip
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import geometry  # noqa: E402

# glass beads (README: sources)
d = 3.0e-3              # bead diameter [m]
MAT = dict(rho=2500.0,  # soda-lime glass [kg/m^3]
           E=2.0e6,     # softened from ~70 GPa so that dt = 5e-5 s (17 % of the Rayleigh time)
           nu=0.22,     # soda-lime glass
           e=0.97,      # Foerster et al. 1994, glass spheres
           mu=0.092)    # Foerster et al. 1994, glass spheres (bead-bead and bead-wall)
g = 9.81
W_BIN, H_BIN, N_SEG = 0.096, 0.160, 72      # bin diameter, height [m], segments round the circle
COUNT = 16000
DT = 5.0e-5
BEVERLOO = dict(C=0.58, k=1.5)              # Beverloo et al. 1961; Nedderman 1992, ch. 10
T_MAX = {5: 1.6, 6: 1.2, 7: 1.0, 8: 0.8, 9: 0.7}  # discharge simulated per D/d [s]
T_FIT0 = 0.2                                # fit starts here (after the opening transient) [s]
EVERY = 100                                 # log every 100 steps (5 ms)
m_bead = MAT["rho"] * math.pi / 6 * d ** 3


def params(bin_stl, plug_stl, **extra):
    """params.in for the decks: one `variable` a value."""
    r = d / 2
    rc = W_BIN / 2 - r - 2e-4
    h = COUNT * math.pi / 6 * d ** 3 / (0.25 * math.pi * rc ** 2)  # the loose charge: solid fraction 0.25
    p = dict(xlo=-W_BIN / 2 - 1e-3, xhi=W_BIN / 2 + 1e-3, zlo=-0.02, zhi=H_BIN + 0.01, skin=5e-4,
             g=g, dt=DT, r=r, r_charge=rc, h_charge=min(r + h, H_BIN - r), count=COUNT,
             settle_min=6000, settle_max=10, settle_chunk=2000, ke_settled=0.5 * m_bead * 0.005 ** 2,
             bin_stl=bin_stl, plug_stl=plug_stl, **MAT)
    p.update(extra)
    return "".join(f"variable {k} string {v}\n" if isinstance(v, str) else f"variable {k} equal {v!r}\n"
                   for k, v in p.items())


def liggghts(work, deck, log):
    """Run one deck in `work` on one rank; return the wall time [s]."""
    shutil.copy(os.path.join(HERE, "liggghts", deck), work)
    shutil.copy(os.path.join(HERE, "liggghts", "in.common"), work)
    t0 = time.time()
    with open(os.path.join(work, log + ".screen"), "w") as f:
        subprocess.run(["liggghts", "-in", deck, "-nocite", "-log", log], cwd=work, stdout=f,
                       stderr=subprocess.STDOUT, check=True)
    return time.time() - t0


def meshes(D, work):
    b, p = geometry.build(D, W_BIN, H_BIN, N_SEG)
    b.export(os.path.join(work, "bin.stl"), file_type="stl_ascii")
    p.export(os.path.join(work, "plug.stl"), file_type="stl_ascii")
    return len(b.faces)


def bulk_density(dump):
    """Bead centres in the core r < W/2 - 3d, 2d < z < z_surface - 2d; z_surface where the layer count halves."""
    a = np.loadtxt(dump, skiprows=9)
    x, y, z = a[:, 1], a[:, 2], a[:, 3]
    rc = W_BIN / 2 - 3 * d
    zc = z[np.hypot(x, y) < rc]
    bins = np.arange(0, zc.max() + d, d / 2)
    n, _ = np.histogram(zc, bins)
    mid = 0.5 * (bins[1:] + bins[:-1])
    plateau = np.median(n[(mid > 2 * d) & (mid < 0.5 * zc.max())])
    z_s = mid[(mid > 2 * d) & (n < 0.5 * plateau)][0]
    lo, hi = 2 * d, z_s - 2 * d
    k = np.count_nonzero((zc > lo) & (zc < hi))
    rho_b = k * m_bead / (math.pi * rc ** 2 * (hi - lo))
    whole = len(a) * m_bead / (math.pi * W_BIN ** 2 / 4 * z_s)  # all beads over the bin up to z_surface
    return dict(rho_b=float(rho_b), solid_fraction=float(rho_b / MAT["rho"]), bed_height=float(z_s),
                core_beads=int(k), core=dict(r_max=rc, z_min=lo, z_max=float(hi)), beads=int(len(a)),
                rho_b_whole_bed=float(whole))


def fill(work):
    w = os.path.join(work, "fill")
    os.makedirs(w, exist_ok=True)
    meshes(5 * d, w)  # bin + plug of any D: the same closed floor
    open(os.path.join(w, "params.in"), "w").write(params("bin.stl", "plug.stl"))
    wall = liggghts(w, "in.fill", "log.fill")
    res = bulk_density(os.path.join(w, "bed.dump"))
    res["wall_time_s"] = wall
    # the settled bed, for a code that starts from the same beads
    with open(os.path.join(w, "bed.dump"), "rb") as f:
        with gzip.open(os.path.join(HERE, "liggghts", "bed.dump.gz"), "wb") as o:
            shutil.copyfileobj(f, o)
    json.dump(res, open(os.path.join(w, "fill.json"), "w"), indent=1)
    print("fill:", res)


def discharge(work, ratio):
    w = os.path.join(work, f"D{ratio}d")
    os.makedirs(w, exist_ok=True)
    ntri = meshes(ratio * d, w)
    shutil.copy(os.path.join(work, "fill", "bed.restart"), w)
    chunk = 2000
    open(os.path.join(w, "params.in"), "w").write(params(
        "bin.stl", "plug.stl", reseat=1000, every=EVERY, chunk=chunk,
        chunks=int(math.ceil(T_MAX[ratio] / DT / chunk)), n_stop=int(0.2 * COUNT)))
    wall = liggghts(w, "in.hopper", "log.hopper")
    json.dump(dict(wall_time_s=wall, triangles=ntri), open(os.path.join(w, "run.json"), "w"))
    print(f"D = {ratio} d: {wall:.0f} s")


def rate(path):
    """Discharge rate [kg/s] from the beads left in the bin: slope over [T_FIT0, end], its standard error,
    and the rates of four equal sub-windows."""
    a = np.loadtxt(path)
    t, m = a[:, 0], a[:, 1] * m_bead
    if t.max() > 1e3:           # `time` not reset: step numbers -> seconds
        t = t * DT
    sel = t >= T_FIT0
    (s, c), cov = np.polyfit(t[sel], m[sel], 1, cov=True)
    edges = np.linspace(t[sel][0], t[sel][-1], 5)
    sub = [-np.polyfit(t[(t >= a0) & (t <= a1)], m[(t >= a0) & (t <= a1)], 1)[0]
           for a0, a1 in zip(edges[:-1], edges[1:])]
    keep = np.arange(0, len(t), 2)  # the series every 10 ms
    return dict(series_t_s=[round(float(x), 4) for x in t[keep]], series_beads_in_bin=[int(x) for x in a[keep, 1]],
                W=-s, W_fit_stderr=math.sqrt(cov[0, 0]), W_subwindows=sub,
                W_subwindow_stderr=float(np.std(sub, ddof=1) / 2), fit_window_s=[float(t[sel][0]),
                float(t[sel][-1])], mass_discharged_kg=float(m[0] - m[-1]),
                beads_left=int(round(m[-1] / m_bead)))


def analyse(work, ratios):
    fl = json.load(open(os.path.join(work, "fill", "fill.json")))
    fl.update(bulk_density(os.path.join(work, "fill", "bed.dump")))
    rho_b = fl["rho_b"]
    C, k = BEVERLOO["C"], BEVERLOO["k"]
    rows = []
    for q in ratios:
        D = q * d
        r = rate(os.path.join(work, f"D{q}d", "discharge.txt"))
        r.update(json.load(open(os.path.join(work, f"D{q}d", "run.json"))))
        wb = C * rho_b * math.sqrt(g) * (D - k * d) ** 2.5
        rows.append(dict(D_over_d=q, D_m=D, W_beverloo=wb, ratio=r["W"] / wb, **r))
    Dk = np.array([r["D_m"] - k * d for r in rows])
    Wm = np.array([r["W"] for r in rows])
    if len(rows) > 3:
        (n, lnA), cn = np.polyfit(np.log(Dk), np.log(Wm), 1, cov=True)  # exponent, k fixed
    else:
        n, lnA = np.polyfit(np.log(Dk), np.log(Wm), 1)
    C_fit = float(np.exp(np.mean(np.log(Wm / (rho_b * math.sqrt(g) * Dk ** 2.5)))))  # C, n = 2.5 and k fixed
    sl, ic = np.polyfit([r["D_m"] for r in rows], Wm ** 0.4, 1)  # W^(2/5) linear in D: C and k free
    out = dict(
        case=dict(bin="cylinder, flat floor, central round orifice", W_bin_m=W_BIN, H_bin_m=H_BIN,
                  segments=N_SEG, d_m=d, count=COUNT, dt_s=DT, g=g, material=MAT,
                  contact="pair gran model hertz tangential history; fix wall/gran ... mesh (same model)",
                  bead_mass_kg=m_bead),
        bed=fl, beverloo=dict(source="Beverloo, Leniger & van de Velde 1961, Chem. Eng. Sci. 15, 260; "
                                     "Nedderman 1992, ch. 10", **BEVERLOO),
        results=rows,
        fits=dict(exponent_k_fixed=float(n), exponent_stderr=float(math.sqrt(cn[0, 0])) if len(rows) > 3 else None, C_best_n2p5_k_fixed=C_fit,
                  C_k_free=float(sl ** 2.5 / (rho_b * math.sqrt(g))), k_free=float(-ic / sl / d),
                  exponent_at_k_free=float(np.polyfit(np.log(np.array([r["D_m"] for r in rows]) + ic / sl),
                                                      np.log(Wm), 1)[0])),
        liggghts=subprocess.run("dpkg-query -W -f '${Version}' liggghts", shell=True, capture_output=True,
                                text=True).stdout or "3.8.0",
        machine=subprocess.run("lscpu | grep 'Model name'", shell=True, capture_output=True,
                               text=True).stdout.split(":")[-1].strip(),
        mpi_ranks=1, python=platform.python_version(),
        wall_time_note="one rank on a 2-core machine shared with other jobs and paused at times: not a speed")
    json.dump(out, open(os.path.join(HERE, "liggghts-results.json"), "w"), indent=1)
    print(f"rho_b = {rho_b:.1f} kg/m^3 (solid fraction {fl['solid_fraction']:.3f}), "
          f"{fl['beads']} beads, bed {fl['bed_height'] * 1e3:.1f} mm")
    print("| D/d | D (mm) | W LIGGGHTS (g/s) | W Beverloo (g/s) | ratio |")
    for r in rows:
        print(f"| {r['D_over_d']} | {r['D_m'] * 1e3:.1f} | {r['W'] * 1e3:.2f} ± {r['W_subwindow_stderr'] * 1e3:.2f}"
              f" | {r['W_beverloo'] * 1e3:.2f} | {r['ratio']:.3f} |")
    print(out["fits"])
    print(f"rho_b over the whole bed {fl['rho_b_whole_bed']:.1f} kg/m^3")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stage", default="all", choices=["fill", "discharge", "analyse", "all"])
    ap.add_argument("--work", default=os.path.join(HERE, "runs"))
    ap.add_argument("--ratios", type=int, nargs="+", default=[5, 6, 7, 8, 9], help="D/d values")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    if a.stage in ("fill", "all"):
        fill(a.work)
    if a.stage in ("discharge", "all"):
        for q in a.ratios:
            discharge(a.work, q)
    if a.stage in ("analyse", "all"):
        analyse(a.work, a.ratios)


if __name__ == "__main__":
    main()
