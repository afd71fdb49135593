"""The cold-model-round bed filled in tuyere and in LIGGGHTS 3.8, side by side (issue 27, "Beyond the box").

Stages (each writes into the run folder, default validation/round-pipe-fill/runs/, or --work DIR):

  prepare   for each seed: the case (cold-model-round, particles.seed = seed), tuyere's charge (`pack`) written
            as cloud.data for LIGGGHTS's read_data, the pipe as pipe.stl (the triangles of
            `tuyere.particles.mesh.round_tuyere`, the closed cylinder tuyere's particles see), params.in
  liggghts  for each seed: liggghts -in in.fill (the two-stage settle) from that same charge
  tuyere    for each seed: `tuyere.particles.settle.settle` from the same charge, the bed saved as tuyere-bed.h5
  bench     the rate of both codes on the seed's charge (--bench-steps steps)
  analyse   the figures of every finished bed, measured alike by the functions below; results.json

    python validation/round-pipe-fill/run.py                        # all stages, seed 1
    python validation/round-pipe-fill/run.py --stage tuyere --seeds 2
    python validation/round-pipe-fill/run.py --stage analyse --seeds 1 2

Needs numpy, scipy, trimesh, h5py (tuyere's venv) and Debian's `liggghts` on the PATH. One thread / one rank:
set NUMBA_NUM_THREADS=1. Nothing is written to tuyere's settled-bed cache (~/.cache/tuyere).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
from liggghts_dump import read_dump  # noqa: E402

DECKS = HERE / "liggghts"
PRESET = "cold-model-round"


# ----------------------------------------------------------------- the case and its geometry

def load_case(seed: int = 1, overrides=()):
    """The preset with ``particles.seed`` = seed (and ``key=value`` overrides)."""
    from tuyere.case import apply_overrides, case_from_dict, read_case_dict

    data, source = read_case_dict(PRESET)
    data = apply_overrides(data, [f"particles.seed={seed}", *overrides])
    return case_from_dict(data, source)


def pipe_mesh(case):
    """The round tuyere's mesh exactly as tuyere's particles see it (`round_tuyere`, via `case_meshes`)."""
    from tuyere.particles.mesh import case_meshes

    meshes = [m for m in case_meshes(case, "settle") if m.name == "tuyere"]
    assert len(meshes) == 1
    return meshes[0]


def write_stl(mesh, path: Path) -> None:
    """``mesh`` (a `MeshWall`) as an ASCII STL in metres, its triangles in tuyere's order and winding."""
    import trimesh

    tm = trimesh.Trimesh(vertices=mesh.vertices, faces=mesh.triangles, process=False)
    path.write_bytes(trimesh.exchange.stl.export_stl_ascii(tm).encode())


def pipe_figures(path: Path) -> dict:
    """What the STL at ``path`` is, read back: watertight, winding, volume, its extent, the radius of its side
    faces' planes about the axis (the circumscribed polygon's inradius = the pipe's outer radius)."""
    import trimesh

    tm = trimesh.load_mesh(str(path), file_type="stl", process=True)
    v = np.asarray(tm.vertices)
    return {"triangles": int(len(tm.faces)), "watertight": bool(tm.is_watertight),
            "winding_consistent": bool(tm.is_winding_consistent), "volume_m3": float(tm.volume),
            "lo_m": v.min(axis=0).tolist(), "hi_m": v.max(axis=0).tolist()}


def liggghts_values(case, seed: int, n_atoms: int) -> dict:
    """Every value of the decks (params.in), from the case."""
    p, w, c, s, d = case.particles, case.walls, case.contact, case.settle, case.domain
    E = lambda G, nu: 2.0 * G * (1.0 + nu)
    # LIGGGHTS's cdt: torque mu_r k_n delta R* between spheres (R* = R_i R_j / (R_i + R_j)), mu_r k_n delta R_i on
    # a wall; tuyere's: mu_r |F_n| R_i on each sphere of a pair and on a wall. So the pair coefficient is doubled
    # (exact for equal spheres, see README) and the wall's is tuyere's.
    mur_wall = case.rolling_friction_wall
    return {
        "seed": seed, "count": n_atoms,
        "length": d.length, "height": d.height, "thickness": d.thickness,
        "E": E(p.shear_modulus, p.poisson_ratio), "nu": p.poisson_ratio,
        "E_wall": E(w.shear_modulus, w.poisson_ratio), "nu_wall": w.poisson_ratio,
        "e": c.restitution,
        "fill_mu": s.fill_friction, "fill_mur": s.fill_rolling_friction,
        "mat_mu_pp": c.friction_particle, "mat_mu_pw": c.friction_wall,
        "mat_mur_pp": 2.0 * c.rolling_friction, "mat_mur_pw": mur_wall,
        "dt": case.dem.settle_step, "skin": case.dem.skin, "g": 9.81,
        "chunk": max(1, round(s.check_interval / case.dem.settle_step)),
        "max_chunks": int(math.ceil(s.max_time / s.check_interval)),
        "ke_settled": s.kinetic_energy_threshold,
        "bench_steps": 2000,
    }


def write_cloud(state, case, path: Path) -> None:
    """tuyere's charge as a LIGGGHTS read_data file (atom_style granular: id type diameter density x y z), the
    box the slot with a margin of 2 mm (5 mm above the top)."""
    d, rho = case.domain, case.particles.density
    m = 0.002
    lines = ["LIGGGHTS data file: tuyere's charge (validation/round-pipe-fill/run.py)", "",
             f"{state.count} atoms", "2 atom types", "",
             f"{-m:.6f} {d.length + m:.6f} xlo xhi", f"{-m:.6f} {d.height + 0.005:.6f} ylo yhi",
             f"{-m:.6f} {d.thickness + m:.6f} zlo zhi", "", "Atoms", ""]
    order = np.argsort(state.ids)
    for k, i in enumerate(order):
        x, y, z = state.position[i]
        lines.append(f"{k + 1} 1 {2 * state.radius[i]:.17g} {rho:.17g} {x:.17g} {y:.17g} {z:.17g}")
    path.write_text("\n".join(lines) + "\n")


def seed_dir(work: Path, seed: int) -> Path:
    return work / f"seed{seed}"


def prepare(work: Path, seed: int) -> None:
    from tuyere.particles.packing import pack

    case = load_case(seed)
    folder = seed_dir(work, seed)
    folder.mkdir(parents=True, exist_ok=True)
    state = pack(case)
    write_cloud(state, case, folder / "cloud.data")
    np.savez(folder / "charge.npz", position=state.position[np.argsort(state.ids)],
             radius=state.radius[np.argsort(state.ids)])
    write_stl(pipe_mesh(case), folder / "pipe.stl")
    values = liggghts_values(case, seed, state.count)
    values["data_file"], values["pipe_stl"] = "cloud.data", "pipe.stl"
    fmt = lambda x: (x if isinstance(x, str) else str(int(x)) if isinstance(x, (int, np.integer))
                     else f"{float(x):.17g}")
    text = "# written by validation/round-pipe-fill/run.py from the cold-model-round preset\n"
    for k, x in values.items():
        text += f"variable {k} string {x}\n" if isinstance(x, str) else f"variable {k} equal {fmt(x)}\n"
    (folder / "params.in").write_text(text)
    for deck in DECKS.glob("in.*"):
        shutil.copy(deck, folder / deck.name)
    print(f"prepared {folder}: {state.count} spheres, pipe.stl {pipe_figures(folder / 'pipe.stl')}")


# ----------------------------------------------------------------- running

def run_liggghts(folder: Path, deck: str) -> float:
    """Run ``deck`` in ``folder`` on one rank; its wall time (s)."""
    env = {**os.environ, "OMPI_MCA_btl_vader_single_copy_mechanism": "none", "OMP_NUM_THREADS": "1"}
    stem = deck.removeprefix("in.")
    t0 = time.perf_counter()
    with open(folder / f"screen.{stem}", "w") as screen:  # not -screen none (3.8.0 writes to it unchecked)
        rc = subprocess.run(["liggghts", "-in", deck, "-nocite", "-log", f"log.{stem}"], cwd=folder, env=env,
                            stdin=subprocess.DEVNULL, stdout=screen, stderr=subprocess.STDOUT).returncode
    wall = time.perf_counter() - t0
    log = (folder / f"log.{stem}").read_text()
    if rc != 0 or "ERROR" in log:
        raise SystemExit(f"liggghts {deck} failed (exit {rc}) in {folder}:\n" + "\n".join(log.splitlines()[-6:]))
    return wall


def charge_state(case, folder: Path):
    from tuyere.particles.state import ParticleState
    from tuyere.particles.system import slot_walls

    ch = np.load(folder / "charge.npz")
    return ParticleState.create(ch["position"], ch["radius"], case.particles.density,
                                n_walls=len(slot_walls(case)))


def run_tuyere(work: Path, seed: int) -> None:
    from tuyere.particles.checkpoint import save_state
    from tuyere.particles.packing import pack
    from tuyere.particles.settle import settle
    from tuyere.particles.state import kinetic_energy

    case = load_case(seed)
    folder = seed_dir(work, seed)
    state = pack(case)  # the very charge cloud.data holds (pack is seeded)
    ch = np.load(folder / "charge.npz")
    assert np.array_equal(state.position[np.argsort(state.ids)], ch["position"])
    t0 = time.perf_counter()
    log = open(folder / "tuyere-settle.log", "w")

    def progress(s):  # one line a chunk: simulated time, KE per sphere, wall time
        ke = kinetic_energy(s) / s.n_bodies
        log.write(f"{s.time:.6f} {ke:.6e} {time.perf_counter() - t0:.1f}\n")
        log.flush()

    state, info = settle(case, state, callback=progress)
    wall = time.perf_counter() - t0
    log.close()
    save_state(folder / "tuyere-bed.h5", state)
    info = {k: v for k, v in info.items() if k != "kinetic_energy_history"} | {
        "kinetic_energy_history": info["kinetic_energy_history"], "wall_s": wall}
    (folder / "tuyere-settle.json").write_text(json.dumps(info, indent=1))
    print(f"tuyere seed {seed}: settled={info['settled']} at {info['settle_sim_time_s']:.3f} s, {wall:.0f} s wall")


def liggghts_fill(work: Path, seed: int) -> None:
    folder = seed_dir(work, seed)
    wall = run_liggghts(folder, "in.fill")
    (folder / "liggghts-wall.json").write_text(json.dumps({"wall_s": wall}))
    print(f"liggghts seed {seed}: {wall:.0f} s wall")


def bench(work: Path, seed: int, steps: int) -> dict:
    """Both codes' rate on the seed's charge (the second-stage law), ``steps`` steps each."""
    from tuyere.particles.system import DEMSystem

    folder = seed_dir(work, seed)
    text = (folder / "params.in").read_text()
    text = "\n".join(line for line in text.splitlines() if not line.startswith("variable bench_steps"))
    (folder / "params.in").write_text(text + f"\nvariable bench_steps equal {steps}\n")
    wl = run_liggghts(folder, "in.bench")
    case = load_case(seed)
    state = charge_state(case, folder)
    system = DEMSystem.from_case(case, case.dem.settle_step)
    system.step(state, 10)  # compile
    t0 = time.perf_counter()
    system.step(state, steps)
    wt = time.perf_counter() - t0
    n = state.count
    out = {"steps": steps, "spheres": n, "liggghts_wall_s": wl, "tuyere_wall_s": wt,
           "liggghts_Mps": n * steps / wl / 1e6, "tuyere_Mps": n * steps / wt / 1e6}
    print(out)
    return out


# ----------------------------------------------------------------- the figures

def liggghts_state(case, path: Path):
    from tuyere.particles.state import ParticleState
    from tuyere.particles.system import slot_walls

    dump = read_dump(path)
    pos = np.stack([dump["x"], dump["y"], dump["z"]], axis=1)
    vel = np.stack([dump["vx"], dump["vy"], dump["vz"]], axis=1)
    omega = np.stack([dump["omegax"], dump["omegay"], dump["omegaz"]], axis=1)
    return ParticleState.create(pos, dump["radius"], case.particles.density, velocity=vel,
                                angular_velocity=omega, n_walls=len(slot_walls(case)))


def tuyere_state(case, path: Path):
    from tuyere.particles.checkpoint import load_state

    return load_state(path)


def regions(case) -> dict:
    """The boxes (x0, x1, y0, y1; all z) the solid fraction is measured in, m. d the mean diameter.

    core: x in [2d, L - 2d], y from 2d above the pipe's top (62 mm) to 2d below the surface (set per bed);
    under_pipe: below the pipe, x 0 .. protrusion, y 0 .. the pipe's bottom (44 mm): the pipe's shadow, which
      the pour reaches only by sideways rolling;
    pipe_band: x 0 .. protrusion + 3d, y within 3d of the pipe's surface (axis +- (R_o + 3d)), the pipe's own
      volume taken out: the beads round the pipe and in front of its tip, where the raceway opens;
    tip_front: x protrusion .. protrusion + 3d, y axis +- (R_o + 3d): just in front of the tip;
    control_band: x 100 .. 160 mm at the band's height, far from the pipe and the side walls: how far two
      codes' beds differ in a box of that size where the pipe plays no part."""
    t, d = case.tuyere, case.particles.diameter
    ro = t.outer / 2
    return {
        "under_pipe": (0.0, t.protrusion, 0.0, t.axis_height - ro),
        "pipe_band": (0.0, t.protrusion + 3 * d, t.axis_height - ro - 3 * d, t.axis_height + ro + 3 * d),
        "tip_front": (t.protrusion, t.protrusion + 3 * d, t.axis_height - ro - 3 * d, t.axis_height + ro + 3 * d),
        "control_band": (0.10, 0.16, t.axis_height - ro - 3 * d, t.axis_height + ro + 3 * d),
    }


def figures(state, case, pipe_volume: float) -> dict:
    """The bed's figures, measured alike for both codes by tuyere's own functions."""
    from tuyere.particles.settle import _volume_in_box, bed_statistics, solid_fraction_profile

    c, r = state.position, state.radius
    thick = case.domain.thickness
    out = bed_statistics(state, case)
    d = case.particles.diameter
    L = case.domain.length
    # the core, split into 3 x 3 sub-boxes for a spread
    t = case.tuyere
    y0 = 2 * d + t.axis_height + t.outer / 2
    y1 = out["bed_height_m"] - 2 * d
    x0, x1 = 2 * d, L - 2 * d
    core = _volume_in_box(c, r, x0, x1, y0, y1) / ((x1 - x0) * (y1 - y0) * thick)
    xs, ys = np.linspace(x0, x1, 4), np.linspace(y0, y1, 4)
    sub = [_volume_in_box(c, r, xs[i], xs[i + 1], ys[j], ys[j + 1]) / ((xs[i + 1] - xs[i]) * (ys[j + 1] - ys[j]) * thick)
           for i in range(3) for j in range(3)]
    out["core_box_m"] = [x0, x1, y0, y1]
    out["solid_fraction_core"] = core
    out["solid_fraction_core_sub"] = sub
    out["solid_fraction_core_sub_sd"] = float(np.std(sub, ddof=1))
    out["solid_fraction_core_sem"] = float(np.std(sub, ddof=1) / math.sqrt(len(sub)))
    for name, (a0, a1, b0, b1) in regions(case).items():
        vol = (a1 - a0) * (b1 - b0) * thick
        if name == "pipe_band":
            vol -= pipe_volume  # the pipe (x 0 .. protrusion) lies wholly inside the band
        out[f"solid_fraction_{name}"] = _volume_in_box(c, r, a0, a1, b0, b1) / vol
        out[f"count_{name}"] = int(np.sum((c[:, 0] > a0) & (c[:, 0] < a1) & (c[:, 1] > b0) & (c[:, 1] < b1)))
    yc, phi = solid_fraction_profile(state, case, 0.01)
    out["profile_dy_m"] = 0.01
    out["profile_y_m"] = yc.tolist()
    out["profile_phi"] = phi.tolist()
    # bed height by the count per layer (layers of d/2: the highest layer whose count is half the core's mean)
    edges = np.arange(0.0, float(c[:, 1].max()) + d, d / 2)
    counts, _ = np.histogram(c[:, 1], edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    inside = (mid > y0) & (mid < y1)
    half = 0.5 * counts[inside].mean()
    k = int(np.flatnonzero(counts >= half)[-1])
    h = mid[k] + ((counts[k] - half) / (counts[k] - counts[k + 1]) * (mid[k + 1] - mid[k]) if k + 1 < len(counts) else 0)
    out["bed_height_count_m"] = float(h)
    ke = 0.5 * np.sum(state.mass * np.sum(state.velocity**2, 1)) + 0.5 * np.sum(state.inertia * np.sum(state.angular_velocity**2, 1))
    out["kinetic_energy_per_sphere_J"] = float(ke / state.count)
    out["max_speed_m_s"] = float(np.sqrt(np.sum(state.velocity**2, 1)).max())
    return out


def log_times(log: Path) -> dict:
    """Stage end times and KE from a LIGGGHTS log."""
    out = {}
    for line in log.read_text().splitlines():
        w = line.split()
        if w[:1] == ["STAGE1"]:
            out["stage1_end_s"], out["stage1_ke_J"] = float(w[4]), float(w[6])
        if w[:1] == ["SETTLED"]:
            out["settled_s"], out["settled_ke_J"], out["steps"] = float(w[4]), float(w[6]), int(w[2])
    return out


def analyse(work: Path, seeds) -> dict:
    from tuyere import __version__

    c1 = load_case(seeds[0])
    results = {"case": PRESET, "seeds": list(seeds), "case_values": c1.model_dump(mode="json"),
               "liggghts_params": liggghts_values(c1, seeds[0], c1.particles.count),
               "charge": "tuyere's pack(case) for each seed, written to cloud.data and read by LIGGGHTS (read_data)",
               "beds": {}}
    for seed in seeds:
        case = load_case(seed)
        folder = seed_dir(work, seed)
        pv = pipe_figures(folder / "pipe.stl")["volume_m3"]
        if (folder / "tuyere-bed.h5").is_file():
            info = json.loads((folder / "tuyere-settle.json").read_text())
            f = figures(tuyere_state(case, folder / "tuyere-bed.h5"), case, pv)
            f.update(code="tuyere", seed=seed, wall_s=info["wall_s"], settled=info["settled"],
                     settle_sim_time_s=info["settle_sim_time_s"], steps=info["steps"],
                     stage1_end_s=_stage1_end(info))
            results["beds"][f"tuyere-s{seed}"] = f
        if (folder / "bed.dump").is_file():
            f = figures(liggghts_state(case, folder / "bed.dump"), case, pv)
            f.update(code="liggghts", seed=seed, **log_times(folder / "log.fill"))
            f["settle_sim_time_s"] = f.get("settled_s")
            if (folder / "liggghts-wall.json").is_file():
                f["wall_s"] = json.loads((folder / "liggghts-wall.json").read_text())["wall_s"]
            results["beds"][f"liggghts-s{seed}"] = f
        if (folder / "bench.json").is_file():
            results.setdefault("bench", {})[f"s{seed}"] = json.loads((folder / "bench.json").read_text())
    results["comparison"] = compare(results["beds"], seeds)
    results["pipe_stl"] = pipe_figures(seed_dir(work, seeds[0]) / "pipe.stl")
    version = subprocess.run(["dpkg-query", "-W", "-f", "${Version}", "liggghts"], capture_output=True, text=True).stdout
    results["versions"] = {"tuyere": __version__, "liggghts": f"LIGGGHTS-PUBLIC 3.8.0 (Debian {version})",
                           "python": platform.python_version(), "numpy": np.__version__}
    results["machine"] = {"cpu": _cpu(), "cores": os.cpu_count(), "threads": "NUMBA_NUM_THREADS=" +
                          os.environ.get("NUMBA_NUM_THREADS", "?") + ", LIGGGHTS one rank"}
    out = HERE / "results.json" if work == HERE / "runs" else work / "results.json"
    out.write_text(json.dumps(results, indent=1))
    table(results)
    print(f"wrote {out}")
    return results


#: the figures compared, each a scalar of `figures`
COMPARED = ("bed_height_m", "bed_height_count_m", "solid_fraction_bulk", "solid_fraction_core",
            "solid_fraction_under_pipe", "solid_fraction_pipe_band", "solid_fraction_tip_front",
            "solid_fraction_control_band", "mean_coordination",
            "stage1_end_s", "settle_sim_time_s")


def compare(beds: dict, seeds) -> dict:
    """Per figure: each code's mean and sample s.d. over the seeds it has, the difference of the means
    (LIGGGHTS - tuyere) and its standard error sqrt(s_t^2/n_t + s_L^2/n_L), the paired differences (the same
    charge, seed by seed) and their mean; and the vertical profile's largest and mean |difference| over the
    10 mm slabs of the bed (0.01 .. 0.36 m) against the slabs' seed-to-seed s.d."""
    out = {}
    both = [s for s in seeds if f"tuyere-s{s}" in beds and f"liggghts-s{s}" in beds]
    for key in COMPARED:
        t = np.array([beds[f"tuyere-s{s}"][key] for s in seeds if f"tuyere-s{s}" in beds], float)
        lg = np.array([beds[f"liggghts-s{s}"][key] for s in seeds if f"liggghts-s{s}" in beds], float)
        if not len(t) or not len(lg):
            continue
        sd = lambda a: float(np.std(a, ddof=1)) if len(a) > 1 else float("nan")
        se = math.sqrt((sd(t) ** 2 / len(t) if len(t) > 1 else 0) + (sd(lg) ** 2 / len(lg) if len(lg) > 1 else 0))
        paired = [beds[f"liggghts-s{s}"][key] - beds[f"tuyere-s{s}"][key] for s in both]
        out[key] = {"tuyere": t.tolist(), "liggghts": lg.tolist(), "tuyere_mean": float(t.mean()),
                    "tuyere_sd": sd(t), "liggghts_mean": float(lg.mean()), "liggghts_sd": sd(lg),
                    "difference": float(lg.mean() - t.mean()), "difference_se": se,
                    "relative_difference": float(lg.mean() / t.mean() - 1),
                    "paired_differences": paired, "paired_mean": float(np.mean(paired)) if paired else None,
                    "paired_se": float(np.std(paired, ddof=1) / math.sqrt(len(paired))) if len(paired) > 1 else None}
    prof = {}
    for code in ("tuyere", "liggghts"):
        rows = [beds[f"{code}-s{s}"] for s in seeds if f"{code}-s{s}" in beds]
        if rows:
            n = min(len(r["profile_phi"]) for r in rows)
            prof[code] = np.array([r["profile_phi"][:n] for r in rows])
            y = np.array(rows[0]["profile_y_m"][:n])
    if len(prof) == 2:
        n = min(prof["tuyere"].shape[1], prof["liggghts"].shape[1])
        sel = (y[:n] > 0.01) & (y[:n] < 0.36)
        diff = prof["liggghts"][:, :n].mean(0) - prof["tuyere"][:, :n].mean(0)
        spread = np.concatenate([prof["tuyere"][:, :n], prof["liggghts"][:, :n]])
        sd = np.std(prof["tuyere"][:, :n], 0, ddof=1) if len(prof["tuyere"]) > 1 else np.zeros(n)
        out["profile"] = {"y_m": y[:n][sel].tolist(), "tuyere_mean": prof["tuyere"][:, :n].mean(0)[sel].tolist(),
                          "liggghts_mean": prof["liggghts"][:, :n].mean(0)[sel].tolist(),
                          "difference": diff[sel].tolist(), "max_abs_difference": float(np.abs(diff[sel]).max()),
                          "mean_difference": float(diff[sel].mean()),
                          "tuyere_seed_sd_per_slab_median": float(np.nanmedian(sd[sel])),
                          "all_beds_sd_per_slab_median": float(np.median(np.std(spread, 0, ddof=1)[sel]))}
    return out


def _stage1_end(info) -> float | None:
    """The end of the fill stage from tuyere's KE history: the first chunk below the threshold."""
    thr = load_case().settle.kinetic_energy_threshold
    for t, ke in info["kinetic_energy_history"]:
        if ke < thr:
            return t
    return None


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def table(results) -> None:
    keys = ["bed_height_m", "bed_height_count_m", "solid_fraction_bulk", "solid_fraction_core", "solid_fraction_core_sem",
            "solid_fraction_under_pipe", "solid_fraction_pipe_band", "solid_fraction_tip_front",
            "solid_fraction_control_band", "mean_coordination",
            "stage1_end_s", "settle_sim_time_s", "wall_s"]
    beds = results["beds"]
    print("figure".ljust(28) + "".join(name.rjust(14) for name in beds))
    for k in keys:
        row = [beds[b].get(k) for b in beds]
        print(k.ljust(28) + "".join((f"{x:14.4f}" if isinstance(x, float) else str(x).rjust(14)) for x in row))


LABELS = {"bed_height_m": ("bed height (solid fraction halves), mm", 1e3, 1),
          "bed_height_count_m": ("bed height (count per layer halves), mm", 1e3, 1),
          "solid_fraction_bulk": ("solid fraction, bulk (`bed_statistics`)", 1, 4),
          "solid_fraction_core": ("solid fraction, core", 1, 4),
          "solid_fraction_under_pipe": ("solid fraction under the pipe (shadow)", 1, 4),
          "solid_fraction_pipe_band": ("solid fraction round the pipe (band)", 1, 4),
          "solid_fraction_tip_front": ("solid fraction in front of the tip", 1, 4),
          "solid_fraction_control_band": ("solid fraction, control box at the band's height (x 100–160 mm)", 1, 4),
          "mean_coordination": ("mean coordination number", 1, 3),
          "stage1_end_s": ("end of the fill stage, s", 1, 3),
          "settle_sim_time_s": ("settled at, s", 1, 3)}


def markdown(results) -> str:
    """The README's table from results.json: per figure each code's seeds, mean +- s.d., the difference of the
    means +- its standard error, and the paired differences."""
    c = results["comparison"]
    rows = ["| figure | tuyere, seeds " + ", ".join(map(str, results["seeds"])) + " | mean ± s.d. | LIGGGHTS, seeds "
            + ", ".join(map(str, results["seeds"])) + " | mean ± s.d. | LIGGGHTS − tuyere ± s.e. | paired differences (same charge) | their mean ± s.e. |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for key, (label, f, nd) in LABELS.items():
        if key not in c:
            continue
        e = c[key]
        fm = lambda x, f=f, nd=nd: f"{x * f:.{nd}f}"
        pm = lambda m, sd, fm=fm: fm(m) + ("" if math.isnan(sd) else f" ± {fm(sd)}")
        rows.append(f"| {label} | {', '.join(map(fm, e['tuyere']))} | {pm(e['tuyere_mean'], e['tuyere_sd'])} | "
                    f"{', '.join(map(fm, e['liggghts']))} | {pm(e['liggghts_mean'], e['liggghts_sd'])} | "
                    f"{e['difference'] * f:+.{nd}f} ± {fm(e['difference_se'])} | "
                    f"{', '.join(f'{x * f:+.{nd}f}' for x in e['paired_differences'])} | "
                    + (f"{e['paired_mean'] * f:+.{nd}f} ± {fm(e['paired_se'])} |" if e.get("paired_se") is not None
                       else "— |"))
    return "\n".join(rows)


def markdown_profile(results, bands=(0.01, 0.04, 0.06, 0.10, 0.15, 0.20, 0.25, 0.30, 0.36)) -> str:
    """The vertical profile's table: the 10 mm slabs' solid fraction (seed means) averaged in height bands."""
    pr = results["comparison"]["profile"]
    y, t, lg = (np.array(pr[k]) for k in ("y_m", "tuyere_mean", "liggghts_mean"))
    rows = ["| y (mm) | tuyere | LIGGGHTS | LIGGGHTS − tuyere |", "| --- | --- | --- | --- |"]
    for a, b in zip(bands[:-1], bands[1:]):
        m = (y > a) & (y < b)
        rows.append(f"| {a * 1e3:.0f}–{b * 1e3:.0f} | {t[m].mean():.4f} | {lg[m].mean():.4f} | {lg[m].mean() - t[m].mean():+.4f} |")
    return "\n".join(rows)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stage", choices=["all", "prepare", "liggghts", "tuyere", "bench", "analyse", "table"],
                    default="all")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--work", type=Path, default=HERE / "runs")
    ap.add_argument("--bench-steps", type=int, default=1000)
    a = ap.parse_args(argv)
    a.work.mkdir(parents=True, exist_ok=True)
    for seed in a.seeds:
        if a.stage in ("all", "prepare"):
            prepare(a.work, seed)
        if a.stage == "bench":
            out = bench(a.work, seed, a.bench_steps)
            (seed_dir(a.work, seed) / "bench.json").write_text(json.dumps(out, indent=1))
        if a.stage in ("all", "liggghts"):
            liggghts_fill(a.work, seed)
        if a.stage in ("all", "tuyere"):
            run_tuyere(a.work, seed)
    if a.stage in ("all", "analyse"):
        analyse(a.work, a.seeds)
    if a.stage == "table":  # the README's table from results.json
        out = HERE / "results.json" if a.work == HERE / "runs" else a.work / "results.json"
        res = json.loads(out.read_text())
        print(markdown(res) + "\n\n" + markdown_profile(res))


if __name__ == "__main__":
    sys.exit(main())
