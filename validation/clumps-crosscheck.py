#!/usr/bin/env python3
"""tuyere, YADE and LIGGGHTS 3.8 on the same rigid clumps, side by side (issue 25, part 5).

The case is validation/clumps-crosscheck.toml: 1500 tetrahedral four-sphere clumps of d_v = 3.5 mm,
PMMA-like (1190 kg/m3, G softened to 10 MPa, nu 0.35, e 0.8, mu 0.4 with beads and walls), no
rolling friction, in a 35 x 35 mm box walled on five sides. The template's sub-sphere centres and
radii, mass and principal moments come from `tuyere.particles.shapes.template`, and the peers are
given those, not their own estimates. Three tests, each code running its own side:

``bed``
    The charge settled in the box: tuyere's own (`pack`: a jittered lattice of random orientations up
    to settle.fill_height; `settle`), YADE's from the same charge (validation/yade/clumps.py), and
    LIGGGHTS's from its own random insertion into the same region (`insert/pack`,
    validation/liggghts-multisphere/in.bed). Each settles in chunks of settle.check_interval until the
    kinetic energy per clump is below settle.kinetic_energy_threshold. The bulk solid fraction, the
    bed's height and the coordination come from `tuyere.particles.settle.bed_statistics` on each code's
    bed (a peer's clumps read back into a tuyere state). ``--charge liggghts`` starts tuyere's or YADE's
    bed from LIGGGHTS's insertion of the same seed instead, which parts the fill from the solver.
``repose``
    A column collapse, `tuyere.particles.repose.angle_of_repose`'s protocol in all three codes: a column
    ``--width`` wide (10 d) and ``--height`` high (14 d, at a solid fraction of 0.6) in a slot
    ``--thickness`` thick between front and back walls (17.7 mm, the cold model's), poured from
    3 heights and settled behind a gate; the gate goes, the right wall stands at 4.5 widths; the heap
    runs ``--collapse-time`` (0.4 s) and settles again. The angle is `surface_profile` and
    `slope_angle` (the highest sub-sphere's top in each bin of one d, fitted between 15 % and 85 % of
    the height at the wall) of each code's heap. tuyere's and YADE's columns start from tuyere's charge
    of the seed, LIGGGHTS's from its own insertion with a seed of its own.
``rate``
    The DEM rate of the settled beds of seed 1, tuyere (`tuyere.particles.bench.bench_dem`, ``--steps``
    steps on its bed, one thread unless NUMBA_NUM_THREADS says otherwise) and LIGGGHTS's multisphere
    (in.bench on its bed, one rank), alternated ``--repeat`` times, with the machine and its load.

Each run keeps its files and figures in OUT/<code>-<test>-s<seed>/ (result.json); ``table`` prints
the three codes side by side.

    python validation/clumps-crosscheck.py tuyere bed --seed 1
    python validation/clumps-crosscheck.py liggghts bed --seed 1
    python validation/clumps-crosscheck.py yade repose --seed 2
    python validation/clumps-crosscheck.py tuyere bed --seed 1 --charge liggghts
    python validation/clumps-crosscheck.py rate --repeat 2
    python validation/clumps-crosscheck.py table
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from liggghts_dump import read_dump  # noqa: E402

CASE = HERE / "clumps-crosscheck.toml"
LIGGGHTS = HERE / "liggghts-multisphere"
YADE = HERE / "yade" / "clumps.py"
CODES = ("tuyere", "yade", "liggghts")


class Refused(Exception):
    """Bad input or a missing prerequisite: one line, exit 2."""


def load(seed: int, overrides=()):
    """The cross-check case with ``particles.seed`` = seed and ``overrides`` (KEY=VALUE, as ``tuyere run --set``)."""
    from tuyere.case import load_case

    return load_case(CASE, [*overrides, f"particles.seed={seed}"])


def geometry(case, args) -> dict:
    """The box each test runs in: the case's for ``bed``; for ``repose`` the column and heap of
    `tuyere.particles.repose.column_case` (the cases) and the peers' box, gate and charge region (m)."""
    from tuyere.case import fill_height

    d = case.particles.diameter
    if args.test == "bed":
        return {"case": case, "box_x": case.domain.length, "box_y": case.domain.height,
                "box_z": case.domain.thickness, "fill_y": fill_height(case), "count": case.particles.count}
    from tuyere.particles.repose import column_case

    width, height = args.width * d, args.height * d
    column, heap = column_case(case, width=width, height=height, thickness=args.thickness, run_out=4.5 * width,
                               walled=True)
    return {"case": column, "heap": heap, "width": width, "height": height, "thickness": args.thickness,
            "box_x": heap.domain.length, "box_y": column.domain.height, "box_z": column.domain.thickness,
            "gate_x": column.domain.length, "fill_y": fill_height(column), "count": column.particles.count,
            "collapse_steps": max(1, round(args.collapse_time / case.dem.step))}


def template_si(case):
    """The case's template at its diameter (m, m^3, m^5 per unit density)."""
    from tuyere.particles.shapes import case_template

    return case_template(case).scaled(case.particles.diameter)


def peer_values(case, geo: dict) -> dict:
    """What the peers take from the case and the test's box: the materials (E = 2 G (1 + nu)), the law's
    e and mu, the step and skin, the settling rule, the count and the template's exact mass and moments."""
    from tuyere.particles.contact import young_modulus

    p, c, t = case.particles, case.contact, template_si(case)
    return {
        "E": young_modulus(p.shear_modulus, p.poisson_ratio), "nu": p.poisson_ratio,
        "E_wall": young_modulus(case.walls.shear_modulus, case.walls.poisson_ratio), "nu_wall": case.walls.poisson_ratio,
        "e": c.restitution, "mu_pp": c.friction_particle, "mu_pw": c.friction_wall, "rho": p.density,
        "dt": case.dem.step, "skin": case.dem.skin, "chunk": max(1, round(case.settle.check_interval / case.dem.step)),
        "ke_threshold": case.settle.kinetic_energy_threshold, "t_max": case.settle.max_time,
        "count": geo["count"], "n_spheres": t.count, "mass": p.density * t.volume,
        "I1": p.density * t.principal_inertia[0], "I2": p.density * t.principal_inertia[1],
        "I3": p.density * t.principal_inertia[2],
        **{k: geo[k] for k in ("box_x", "box_y", "box_z", "fill_y", "gate_x", "collapse_steps") if k in geo},
    }


def _prime(n: int) -> int:
    """The first prime >= n (LIGGGHTS's seeds are primes above 10000)."""
    while n < 2 or any(n % k == 0 for k in range(2, math.isqrt(n) + 1)):
        n += 1
    return n


# ----------------------------------------------------------------- reading a peer's clumps back

def clump_state(case, sub_position, sub_radius, owner, *, n_walls: int):
    """A tuyere `ParticleState` of a peer's clumps: sub-sphere centres (N, 3) m, radii (N,) m and the
    index of each one's body (N,). The body's centre is its sub-spheres' mean (the template's centre of
    mass: its centres sum to zero), its offsets those of its sub-spheres in space, its orientation the
    identity; shares and moments the template's. Its solid fractions and contacts are the peer's; stepped, it
    moves as the peer's clumps only for a template with equal principal moments (a spherical top: any frame
    is principal). Returns (state, the largest departure of a body's sub-sphere distances from the
    template's, m)."""
    from tuyere.particles.state import ParticleState

    t = template_si(case)
    if np.abs(t.centres.sum(axis=0)).max() > 1e-12 * t.diameter:
        raise Refused(f"{t.name}: its sub-spheres' centres do not average to its centre of mass; "
                         "clump_state takes the mean as the centre")
    s = t.count
    order = np.argsort(owner, kind="stable")
    pos, rad, owner = np.asarray(sub_position)[order], np.asarray(sub_radius)[order], np.asarray(owner)[order]
    nb = len(pos) // s
    if len(pos) != nb * s or np.any(np.bincount(owner, minlength=nb) != s):
        raise Refused(f"the peer's bed does not hold whole {t.name} clumps of {s} spheres ({len(pos)} spheres)")
    sub = pos.reshape(nb, s, 3)
    centre = sub.mean(axis=1)
    offset = sub - centre[:, None, :]
    pair = lambda a: np.sort(np.linalg.norm(a[..., :, None, :] - a[..., None, :, :], axis=-1).reshape(*a.shape[:-2], -1), axis=-1)
    shape_err = float(np.abs(pair(offset) - pair(t.centres)[None]).max())
    state = ParticleState.create_clumps(
        centre, np.tile([1.0, 0.0, 0.0, 0.0], (nb, 1)), offset=offset.reshape(-1, 3), radius=rad,
        share=np.tile(t.sub_volumes, nb), start=np.arange(nb + 1) * s, inertia=np.tile(t.principal_inertia, (nb, 1)),
        density=case.particles.density, n_walls=n_walls)
    return state, shape_err


def heap_angle(position, radius, box_x: float, d: float) -> dict:
    """The heap's angle (`tuyere.particles.repose.surface_profile` and `slope_angle`, bins of one d)."""
    from tuyere.particles.repose import slope_angle, surface_profile

    x, top = surface_profile(position, radius, box_x, d)
    angle, err = slope_angle(x, top)
    return {"angle_deg": angle, "angle_stderr_deg": err, "heap_height_m": float(np.nanmean(top[:2])),
            "profile_x_m": x.tolist(), "profile_top_m": [None if math.isnan(v) else float(v) for v in top]}


def charge(args, case, geo) -> np.ndarray:
    """The clumps a run starts from, at rest: (B, S, 3) sub-sphere centres, m. ``--charge tuyere``: tuyere's
    `pack` of the test's case (the bodies' centres plus their turned template centres); ``liggghts``: the
    LIGGGHTS run's insertion of the same test and seed (its charge.dump)."""
    t = template_si(case)
    if args.charge == "liggghts":
        path = args.out / f"liggghts-{args.test}-s{args.seed}" / "charge.dump"
        if not path.is_file():
            raise Refused(f"{path}: not found; run `liggghts {args.test} --seed {args.seed}` first")
        dump = read_dump(path)
        order = np.lexsort((dump["id"], dump["mol"]))
        return np.stack([dump["x"], dump["y"], dump["z"]], axis=1)[order].reshape(-1, t.count, 3)
    from scipy.spatial.transform import Rotation

    from tuyere.particles.packing import pack

    b = pack(geo["case"]).bodies
    rot = Rotation.from_quat(b.orientation[:, [1, 2, 3, 0]]).as_matrix()  # scipy: scalar last
    return b.position[:, None, :] + np.einsum("bij,sj->bsi", rot, t.centres)


def bed_figures(state, case) -> dict:
    from tuyere.particles.settle import bed_statistics

    return {k: float(v) if k != "particles" else int(v) for k, v in bed_statistics(state, case).items()}


# ----------------------------------------------------------------- the three codes

def run_tuyere(args, case, geo, folder: Path) -> dict:
    import numba

    from tuyere.particles.checkpoint import save_state
    from tuyere.particles.repose import angle_of_repose
    from tuyere.particles.settle import settle
    from tuyere.particles.system import slot_walls

    if args.test == "repose" and args.charge != "tuyere":
        raise Refused("tuyere repose: angle_of_repose pours its own charge (--charge tuyere)")
    wall0 = time.perf_counter()
    out = {"threads": numba.get_num_threads()}
    if args.test == "bed":
        start = None
        if args.charge != "tuyere":
            i = template_si(case).principal_inertia
            if np.ptp(i) > 1e-6 * i.max():  # clump_state's bodies are unturned, their offsets in space
                raise Refused(f"--charge liggghts: tuyere steps the charge as read back, which needs a template "
                                 f"with equal principal moments (the tetrahedron); {case.particles.shape} has {i}")
            sub = charge(args, case, geo)
            start, _ = clump_state(case, sub.reshape(-1, 3), np.tile(template_si(case).radii, len(sub)),
                                   np.repeat(np.arange(len(sub)), sub.shape[1]), n_walls=len(slot_walls(case)))
        state, info = settle(case, start)
        save_state(folder / "settled.h5", state)
        out.update(bed_figures(state, case), settled=info["settled"], settle_time_s=info["settle_sim_time_s"],
                   steps=info["steps"])
        # the peers' path on tuyere's own bed: its sub-spheres read back as a peer's are, measured again
        back, _ = clump_state(case, state.position, state.radius, state.body, n_walls=len(slot_walls(case)))
        out["read_back_solid_fraction_bulk"] = bed_figures(back, case)["solid_fraction_bulk"]
    else:
        r = angle_of_repose(case, width=geo["width"], height=geo["height"], thickness=geo["thickness"],
                            collapse_time=args.collapse_time, walled=True)
        out.update({k: r[k] for k in ("angle_deg", "angle_stderr_deg", "heap_height_m", "particles", "settled")})
    out["wall_time_s"] = time.perf_counter() - wall0
    return out


def run_yade(args, case, geo, folder: Path) -> dict:
    from tuyere.particles.system import slot_walls

    if shutil.which("yade") is None:
        raise Refused("yade: not found (apt-get install yade python3-yade)")
    t = template_si(case)
    v = peer_values(geo["case"], geo)
    spec = {"mode": args.test, "dt": v["dt"], "skin": v["skin"], "chunk": v["chunk"], "ke_threshold": v["ke_threshold"],
            "t_max": v["t_max"], "collapse_steps": v.get("collapse_steps", 0),
            "material": {k: v[k] for k in ("E", "nu", "E_wall", "nu_wall", "e", "mu_pp", "mu_pw", "rho")},
            "box": {k: v[k] for k in ("box_x", "box_z", "gate_x") if k in v},
            "template": {"radii": t.radii.tolist(), "mass": v["mass"], "inertia": [v["I1"], v["I2"], v["I3"]]},
            "charge": charge(args, case, geo).tolist()}
    (folder / "spec.json").write_text(json.dumps(spec))
    with open(folder / "log.yade", "w") as log:
        rc = subprocess.run(["yade", "-j", "1", "-n", "-x", str(YADE), "spec.json", "out.npz"], cwd=folder,
                            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL).returncode
    if rc != 0 or not (folder / "out.npz").is_file():
        tail = (folder / "log.yade").read_text().splitlines()[-5:]
        raise SystemExit(f"yade failed (exit {rc}); {folder / 'log.yade'} ends:\n" + "\n".join(tail))
    res = np.load(folder / "out.npz")
    info = json.loads(str(res["info"]))
    out = {"settled": info["settled"], "settle_time_s": info["settle_time_s"], "steps": info["steps"],
           "wall_time_s": info["wall_time_s"], "yade_version": info["yade_version"],
           **{k: info[k] for k in ("clump_mass_kg", "clump_inertia_kg_m2", "member_mass_kg") if k in info}}
    if args.test == "bed":
        state, err = clump_state(case, res["sub_position"], res["sub_radius"], res["sub_body"],
                                 n_walls=len(slot_walls(case)))
        out.update(bed_figures(state, case), template_error_m=err)
    else:
        out.update(heap_angle(res["sub_position"], res["sub_radius"], v["box_x"], case.particles.diameter),
                   particles=int(res["position"].shape[0]))
    return out


def run_liggghts(args, case, geo, folder: Path) -> dict:
    from tuyere.particles.system import slot_walls

    if shutil.which("liggghts") is None:
        raise Refused("liggghts: not found (apt-get install liggghts)")
    v = peer_values(geo["case"], geo)
    v["seed"] = _prime(15485863 + 1000 * args.seed)
    write_liggghts_inputs(folder, case, v)
    deck = f"in.{args.test}"
    wall0 = time.perf_counter()
    liggghts(folder, deck)
    out = {"wall_time_s": time.perf_counter() - wall0, "liggghts_seed": v["seed"]}
    log = (folder / f"log.{args.test}").read_text()
    settled = [line.split() for line in log.splitlines() if line.startswith("SETTLED")]
    out.update(settle_time_s=float(settled[0][6]), settled=all(float(s[-1]) < v["ke_threshold"] for s in settled),
               steps=int(settled[-1][4]))
    dump = read_dump(folder / "final.dump")
    pos = np.stack([dump["x"], dump["y"], dump["z"]], axis=1)
    if args.test == "bed":
        state, err = clump_state(case, pos, dump["radius"], dump["mol"].astype(np.int64) - 1,
                                 n_walls=len(slot_walls(case)))
        out.update(bed_figures(state, case), template_error_m=err)
    else:
        out.update(heap_angle(pos, dump["radius"], v["box_x"], case.particles.diameter),
                   particles=int(len(np.unique(dump["mol"]))))
    return out


def write_liggghts_inputs(folder: Path, case, values: dict) -> None:
    """The decks, params.in (one ``variable`` a value) and template.multisphere (x y z r a line, m) in ``folder``."""
    for deck in LIGGGHTS.glob("in.*"):
        shutil.copy(deck, folder / deck.name)
    fmt = lambda x: str(int(x)) if isinstance(x, (int, np.integer)) else f"{float(x):.17g}"
    (folder / "params.in").write_text("# written by validation/clumps-crosscheck.py from validation/clumps-crosscheck.toml\n"
                                      + "".join(f"variable {k} equal {fmt(x)}\n" for k, x in values.items()))
    t = template_si(case)
    (folder / "template.multisphere").write_text("".join(f"{c[0]:.17g} {c[1]:.17g} {c[2]:.17g} {r:.17g}\n"
                                                         for c, r in zip(t.centres, t.radii)))


def liggghts(folder: Path, deck: str) -> None:
    """Run ``deck`` in ``folder`` on one rank; exit with the log's last lines on failure."""
    env = {**os.environ, "OMPI_MCA_btl_vader_single_copy_mechanism": "none"}
    stem = deck.removeprefix("in.")
    # the screen goes to a file: LIGGGHTS 3.8 writes to it unchecked (insert/pack's Region::reset_random
    # crashes under -screen none)
    with open(folder / f"screen.{stem}", "w") as screen:
        rc = subprocess.run(["liggghts", "-in", deck, "-nocite", "-log", f"log.{stem}"], cwd=folder, env=env,
                            stdin=subprocess.DEVNULL, stdout=screen, stderr=subprocess.STDOUT).returncode
    log = folder / f"log.{stem}"
    if rc != 0 or "ERROR" in log.read_text():
        tail = log.read_text().splitlines()[-5:]
        raise SystemExit(f"liggghts {deck} failed (exit {rc}); {log} ends:\n" + "\n".join(tail))


# ----------------------------------------------------------------- the rate pair

def rate(args) -> None:
    from tuyere.machine import machine_info
    from tuyere.particles.bench import bench_dem
    from tuyere.particles.checkpoint import load_state

    case = load(1, args.overrides)
    bed_t, bed_l = args.out / "tuyere-bed-s1", args.out / "liggghts-bed-s1"
    for need in (bed_t / "settled.h5", bed_l / "bed.restart"):
        if not need.is_file():
            raise Refused(f"{need}: not found; run the seed-1 beds first (tuyere bed, liggghts bed)")
    state = load_state(bed_t / "settled.h5")
    folder = args.out / "rate"
    folder.mkdir(parents=True, exist_ok=True)
    v = peer_values(case, geometry(case, argparse.Namespace(test="bed")))
    v["bench_steps"] = args.steps
    write_liggghts_inputs(folder, case, v)
    shutil.copy(bed_l / "bed.restart", folder / "bed.restart")
    rows = []
    for k in range(args.repeat):
        load0 = os.getloadavg()[0]
        r = bench_dem(case, steps=args.steps, settled_state=state)
        rows.append({"code": "tuyere", "round": k + 1, "load_before": load0, "wall_s": r["wall_s"],
                     "sub_sphere_steps_per_s": state.count * args.steps / r["wall_s"],
                     "body_steps_per_s": state.n_bodies * args.steps / r["wall_s"], "threads": r["threads"],
                     "builds": r["builds"], "pairs": r["pairs"]})
        load0 = os.getloadavg()[0]
        liggghts(folder, "in.bench")
        loop = re.findall(r"Loop time of (\S+) on \d+ procs for \d+ steps with (\d+) atoms",
                          (folder / "log.bench").read_text())[-1]
        wall, atoms = float(loop[0]), int(loop[1])
        rows.append({"code": "liggghts", "round": k + 1, "load_before": load0, "wall_s": wall,
                     "sub_sphere_steps_per_s": atoms * args.steps / wall,
                     "body_steps_per_s": atoms / v["n_spheres"] * args.steps / wall, "ranks": 1})
        print(json.dumps(rows[-2]), json.dumps(rows[-1]), sep="\n", flush=True)
    ratios = [rows[i]["sub_sphere_steps_per_s"] / rows[i + 1]["sub_sphere_steps_per_s"] for i in range(0, len(rows), 2)]
    lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout if shutil.which("lscpu") else ""
    result = {"test": "rate", "steps": args.steps, "rows": rows, "tuyere_over_liggghts": ratios,
              "machine": machine_info(), "lscpu": lscpu, "load_after": os.getloadavg()[0]}
    (folder / "result.json").write_text(json.dumps(result, indent=1))
    print(json.dumps({"tuyere_over_liggghts": ratios}))


# ----------------------------------------------------------------- the table

def _join(rows, fmt) -> str:
    return ", ".join(fmt(r) for r in rows)


def table(args) -> None:
    """The runs in OUT, by test and code. "vs tuyere": the mean over seeds of each run's difference from
    tuyere's run of the same seed on its own charge (LIGGGHTS's runs, and those from LIGGGHTS's charge, also
    from tuyere's run from that charge)."""
    results, by_seed = {}, {}
    for path in sorted(args.out.glob("*-*-s*/result.json")):
        r = json.loads(path.read_text())
        r.setdefault("charge", "tuyere")
        own = r["charge"] in ("tuyere", r["code"])
        results.setdefault((r["test"], r["code"] if own else f"{r['code']} from LIGGGHTS's charge"), []).append(r)
        if r["code"] == "tuyere":
            by_seed[(r["test"], r["charge"], r["seed"])] = r
    labels = [*CODES, *(f"{code} from LIGGGHTS's charge" for code in CODES[:2])]

    def versus(rs, key, charge) -> str:
        """The mean relative difference (%) from tuyere's runs of the same seeds on ``charge``."""
        d = [100 * (r[key] / by_seed[k][key] - 1) for r in rs
             if (k := (r["test"], charge, r["seed"])) in by_seed and by_seed[k] is not r]
        return f"{np.mean(d):+.2f} %" if d else "—"

    print("| code | seeds | bulk solid fraction | vs tuyere (its charge) | vs tuyere (LIGGGHTS's charge) | "
          "bed height (mm) | coordination | settled at (s) | wall (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for code in labels:
        rs = results.get(("bed", code), [])
        if rs:
            cells = [_join(rs, lambda r: str(r["seed"])), _join(rs, lambda r: f"{r['solid_fraction_bulk']:.4f}"),
                     versus(rs, "solid_fraction_bulk", "tuyere"), versus(rs, "solid_fraction_bulk", "liggghts"),
                     _join(rs, lambda r: f"{1e3 * r['bed_height_m']:.1f}"),
                     _join(rs, lambda r: f"{r['mean_coordination']:.2f}"), _join(rs, lambda r: f"{r['settle_time_s']:.2f}"),
                     _join(rs, lambda r: f"{r['wall_time_s']:.0f}")]
            print(f"| {code} | " + " | ".join(cells) + " |")
    print()
    print("| code | seeds | angle of repose (deg) | mean ± s.d. over seeds | vs tuyere (deg) | heap at the wall (mm) | "
          "clumps | wall (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    a0 = np.mean([r["angle_deg"] for r in results.get(("repose", "tuyere"), [])] or [math.nan])
    for code in labels:
        rs = results.get(("repose", code), [])
        if rs:
            a = np.array([r["angle_deg"] for r in rs])
            sd = f" ± {a.std(ddof=1):.1f}" if len(a) > 1 else ""
            cells = [_join(rs, lambda r: str(r["seed"])),
                     _join(rs, lambda r: f"{r['angle_deg']:.1f} ± {r['angle_stderr_deg']:.1f}"), f"{a.mean():.1f}{sd}",
                     f"{a.mean() - a0:+.1f}", _join(rs, lambda r: f"{1e3 * r['heap_height_m']:.1f}"),
                     str(rs[0]["particles"]), _join(rs, lambda r: f"{r['wall_time_s']:.0f}")]
            print(f"| {code} | " + " | ".join(cells) + " |")
    rate_file = args.out / "rate" / "result.json"
    if rate_file.is_file():
        r = json.loads(rate_file.read_text())
        m = r["machine"]
        print()
        print(f"DEM rate, {r['steps']} steps of the seed-1 beds ({m['cpu']}, {m['cores']} cores):")
        print("| code | round | load before | wall (s) | sub-sphere-steps/s | clump-steps/s |")
        print("| --- | --- | --- | --- | --- | --- |")
        for row in r["rows"]:
            print(f"| {row['code']} | {row['round']} | {row['load_before']:.1f} | {row['wall_s']:.2f} | "
                  f"{row['sub_sphere_steps_per_s']:.3g} | {row['body_steps_per_s']:.3g} |")
        print("tuyere / LIGGGHTS: " + ", ".join(f"{x:.2f}" for x in r["tuyere_over_liggghts"]))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("runs/clumps-crosscheck"), help="folder of the runs")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a key of the case (a smaller trial: --set particles.count=200)")
    sub = ap.add_subparsers(dest="command", required=True)
    for code in CODES:
        p = sub.add_parser(code, help=f"{code}'s side of a test")
        p.add_argument("test", choices=("bed", "repose"))
        p.add_argument("--seed", type=int, default=1, help="tuyere's particles.seed (LIGGGHTS: a prime of its own)")
        if code != "liggghts":
            p.add_argument("--charge", choices=("tuyere", "liggghts"), default="tuyere",
                           help="start from tuyere's pack or from the LIGGGHTS run's insertion (its charge.dump)")
        p.add_argument("--width", type=float, default=10.0, help="repose: the column's width, diameters")
        p.add_argument("--height", type=float, default=14.0, help="repose: the column's height, diameters")
        p.add_argument("--thickness", type=float, default=0.0177, help="repose: the slot between the front and back walls, m")
        p.add_argument("--collapse-time", type=float, default=0.4, help="repose: the heap's run before it settles, s")
    p = sub.add_parser("rate", help="the DEM rate pair on the seed-1 beds")
    p.add_argument("--steps", type=int, default=1000)
    p.add_argument("--repeat", type=int, default=2)
    sub.add_parser("table", help="the three codes side by side")
    args = ap.parse_args(argv)
    from tuyere.errors import CaseError

    try:
        return _run(args)
    except (CaseError, Refused) as err:
        print(f"clumps-crosscheck: {err}", file=sys.stderr)
        return 2


def _run(args) -> None:
    if args.command == "rate":
        return rate(args)
    if args.command == "table":
        return table(args)
    case = load(args.seed, args.overrides)
    args.charge = getattr(args, "charge", "liggghts")
    geo = geometry(case, args)
    folder = args.out / (f"{args.command}-{args.test}-s{args.seed}"
                         + ("" if args.charge in ("tuyere", args.command) else f"-from-{args.charge}"))
    folder.mkdir(parents=True, exist_ok=True)
    run = {"tuyere": run_tuyere, "yade": run_yade, "liggghts": run_liggghts}[args.command]
    result = {"code": args.command, "test": args.test, "seed": args.seed, "charge": args.charge,
              **run(args, case, geo, folder)}
    if args.test == "repose":
        result.update({k: geo[k] for k in ("width", "height", "thickness")}, collapse_time_s=args.collapse_time)
    (folder / "result.json").write_text(json.dumps(result, indent=1))
    print(json.dumps({k: v for k, v in result.items() if not k.startswith("profile")}))


if __name__ == "__main__":
    sys.exit(main())
