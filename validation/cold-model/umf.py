"""The cold-model bed's minimum fluidisation as built: a uniform inflow through the floor, stepped up.

Usage:
    python validation/cold-model/umf.py [--front-back walls|periodic] [--width W] [--density RHO]
        [--velocities U1,U2,...] [--plateau S] [--stop-rise D] [--json OUT]
    python validation/cold-model/umf.py --figure OUT.png RUN.json [RUN.json ...]

The bed is a section of the `cold-model` preset's slot: the same beads (PMMA, 3-4 mm, the preset's
contact values), the same 17.7 mm thickness with the front and back walls (``--front-back walls``, the
preset) or without them (``periodic``: the spheres and the gas periodic in z), the same 0.6 m height,
but ``--width`` wide (default 52.9 mm = 12 of the preset's 4.41 mm gas cells, 15 bead diameters; the
full 260 mm slot costs five times as much) with as many beads as the preset puts over that width
(43 000 x W / 0.26 m), so that it settles to the preset's height. Its side walls are frictionless
(``walls.stress_free = ["left", "right"]``): they stand for the bed on either side in the full slot,
where the side walls are 0.07 of the wall area; only the front and back walls and the floor carry
the bed by friction. The tuyere is moved out of the way (a 4 mm stub at the top corner). The bed is
settled as the preset's (`tuyere.runner.cached_settled_bed`, kept in the settled-bed cache).

Air then enters through the whole floor (a floor inlet grid, as tests/test_coupling_bed.py builds
one) at the superficial velocity of each plateau in turn (``--velocities``, each ``--plateau`` s
long, default 0.08, 0.01 s ramps between them), the gas on the preset's 4.4 mm cells, laminar (the flow is uniform:
k-epsilon has nothing to produce from but the walls), a fixed gas step of 50 DEM steps (6e-4 s). The
run stops after the plateau at which the bed's centre of mass has risen by ``--stop-rise`` bead
diameters (default 2) above the settled bed.

Prints a Markdown table, one row a plateau (values over its second half, after the ramp):
- ``U``: the superficial velocity, m/s; ``dp``: the bed's pressure drop (the floor row's mean modified
  pressure minus the outlet's), kPa, and over the bed's buoyant weight per floor area
  W'/A = N m (1 - rho_g / rho_p) g / (W T);
- ``rise``: the centre of mass's height above the settled bed's at the plateau's end, mm; ``rate``: its
  rate over the plateau's second half, mm/s; ``top``: the surface's height (99th percentile of y + r), m;
- the share of the bed's weight on the front + back walls and on the floor at the plateau's end, from
  the contact law (`DEMSystem.wall_forces`; the settled bed's on the first line).

Then the bed's own figures (height, solid fractions: the interior of `bed_statistics` and the mean
over the bed, N V_p / (W T H)) and the minimum fluidisation velocities:
- ``u_lift``: the lowest plateau over whose second half the centre of mass rises at least 5 mm/s
  (1.4 d/s, ten times the settled bed's creep) with no fall back on later plateaus: the bed lifts;
- ``u_mf_dp``: where the fixed bed's pressure drop (a U + b U^2 fitted through the plateaus below
  u_lift) reaches W'/A, the textbook reading of a Δp-U curve (Kunii & Levenspiel, Fluidization
  Engineering, 2nd ed., 1991, ch. 3);
- Wen & Yu's (AIChE Chem. Eng. Prog. Symp. Ser. 62 (1966) 100) and Ergun's at the bed's interior
  solid fraction and at its mean one (`tuyere.similarity`), and Eisfeld & Schnitzlein's wall-corrected
  Ergun (Chem. Eng. Sci. 56 (2001) 4321) at the interior solid fraction with the slot's hydraulic
  diameter (the full 260 x 17.7 mm slot's, 33.1 mm, and the front and back walls only for
  ``periodic``: none, an unbounded bed).

``--json OUT`` writes the rows and figures; ``--figure`` draws dp/(W'/A) and the rise against U for
one or more such files. ``--bed RUN_DIR`` runs nothing: for a settled full bed (``tuyere run cold-model
--settle-only``, any ``--set``) it prints the same u_mf correlations at that bed's solid fractions, the
superficial velocities of Table A2's 16 m3/h and the text's 20 m3/h over the slot, and their ratios.

Cost here (2026-12-24, this 2-core machine shared with other runs at a load of 6-10, one numba thread):
the settle 1-2 min, each 0.08 s plateau of the 8 750 beads 17-30 s, a ladder of 10-14 plateaus 3.5-6.5 min.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from tuyere.case import case_from_dict, load_case
from tuyere.constants import STANDARD_GRAVITY as G
from tuyere.coupling.stepper import CoupledStepper
from tuyere.gas import GasGrid
from tuyere.particles.settle import bed_statistics
from tuyere.runner import cached_settled_bed
from tuyere.similarity import (eisfeld_schnitzlein_minimum_fluidisation_velocity, hydraulic_diameter,
                               minimum_fluidisation_velocity, wen_yu_minimum_fluidisation_velocity)

#: the preset's slot and charge, which the section is cut from
FULL_LENGTH, FULL_COUNT = 0.26, 43000
#: the bed lifts: a centre-of-mass rise rate over a plateau's second half above this, m/s
LIFT_RATE = 5e-3
DEFAULT_VELOCITIES = "0.3,0.5,0.7,0.8,0.9,0.95,1.0,1.05,1.1,1.15,1.2,1.3,1.4,1.6,1.8,2.0,2.2"


def section_case(front_back: str, width: float, density: float, velocities, plateau: float):
    """The preset's slot cut to ``width`` (m) with its charge, floor-blown at ``velocities`` (m/s), each
    ``plateau`` s, with front and back walls or periodic z (``front_back``), particles of ``density``."""
    data = load_case("cold-model").model_dump(mode="json")
    nx = round(width / (FULL_LENGTH / data["gas"]["cells"][0]))
    data["name"] = f"cold-model-section-{front_back}-{width * 1e3:.1f}mm-rho{density:g}"
    data["domain"]["length"] = width
    data["particles"].update(count=round(FULL_COUNT * width / FULL_LENGTH), density=density)
    data["walls"].update(front_back=front_back == "walls", stress_free=["left", "right"])
    data["tuyere"].update(side=0.004, protrusion=0.004, axis_height=data["domain"]["height"] - 0.005)
    data["gas"].update(cells=[nx, data["gas"]["cells"][1], data["gas"]["cells"][2]], turbulence="laminar",
                       step=50 * data["dem"]["step"])
    data["blast"].update(schedule=[[float(u), plateau] for u in velocities], ramp_time=0.01, ramp_s=0.01)
    data["time"].pop("end")
    data["morphology"].pop("window")
    return case_from_dict(data, data["name"])


def floor_grid(case) -> GasGrid:
    """The case's gas cells over the slot, the whole floor an inlet, z as the spheres' (walls or periodic)."""
    d = case.domain
    nx, ny, nz = case.gas.cells
    floor = np.zeros((nx, ny + 1, nz), bool)
    floor[:, 0, :] = True
    z = "wall" if case.walls.front_back else "periodic"
    return GasGrid.box((d.length, d.height, d.thickness), (nx, ny, nz), bc=("wall", ("wall", "outlet"), z),
                       inlet_axis=1, inlet=floor)


def weight_shares(dem, state) -> dict:
    """The share of the bed's weight on the front + back walls and on the floor (contact law)."""
    loads = dem.wall_forces(state)
    weight = state.mass.sum() * G
    walls = sum(-loads[w][1] for w in ("front", "back") if w in loads) / weight
    return {"front_back": float(walls), "floor": float(-loads["floor"][1] / weight)}


def centre_height(state) -> float:
    return float(np.average(state.position[:, 1], weights=state.mass))


def surface(state) -> float:
    return float(np.percentile(state.position[:, 1] + state.radius, 99))


def run_ladder(case, state, stop_rise: float, log=print) -> dict:
    """Blow the plateaus of ``case`` through the floor of ``state``'s bed; the per-plateau rows."""
    stepper = CoupledStepper(case, grid=floor_grid(case))
    d = case.particles.diameter
    rho_g, rho_p = case.gas.density, case.particles.density
    area = case.domain.length * case.domain.thickness
    weight_pa = state.mass.sum() * (1 - rho_g / rho_p) * G / area
    y0 = centre_height(state)
    settled = weight_shares(stepper.dem, state)
    gas = stepper.initial_gas(state)
    n = stepper.interval(gas)
    dt = n * stepper.dem.dt
    rows, wall0 = [], time.perf_counter()
    for plateau in case.plateaus():
        series = []
        while gas.time < plateau.end - 0.5 * dt:
            gas = stepper.advance(state, gas, n)
            series.append((gas.time, stepper.gas.pressure_drop(gas), centre_height(state)))
        s = np.array(series)
        half = s[:, 0] >= plateau.start + 0.5 * (plateau.end - plateau.start)
        rate = np.polyfit(s[half, 0], s[half, 2], 1)[0] if half.sum() > 1 else 0.0
        dp = float(np.median(s[half, 1]))
        row = {"u_m_s": plateau.velocity, "dp_pa": dp, "dp_over_weight": dp / weight_pa,
               "rise_mm": 1e3 * (s[-1, 2] - y0), "rise_rate_mm_s": 1e3 * float(rate), "top_m": surface(state),
               "shares": weight_shares(stepper.dem, state), "wall_s": time.perf_counter() - wall0}
        rows.append(row)
        log(f"U {row['u_m_s']:.3g} m/s: dp {dp:.0f} Pa ({row['dp_over_weight']:.3f} W'/A), rise {row['rise_mm']:.2f} mm "
            f"({row['rise_rate_mm_s']:.2f} mm/s), front+back {row['shares']['front_back']:.3f}, "
            f"floor {row['shares']['floor']:.3f}, {row['wall_s']:.0f} s")
        if row["rise_mm"] > stop_rise * d * 1e3:
            break
    return {"weight_per_area_pa": weight_pa, "settled_shares": settled, "rows": rows,
            "gas_step_s": dt, "wall_time_s": time.perf_counter() - wall0}


def lift_velocity(rows):
    """The lowest plateau velocity from which on every plateau's centre of mass rises at least `LIFT_RATE`."""
    for k, r in enumerate(rows):
        if all(q["rise_rate_mm_s"] >= 1e3 * LIFT_RATE for q in rows[k:]):
            return r["u_m_s"], k
    return None, len(rows)


def dp_line_velocity(rows, below: int, weight_pa: float):
    """Where a U + b U^2, fitted by least squares to the first ``below`` plateaus, reaches weight_pa; None
    with fewer than two."""
    if below < 2:
        return None
    u = np.array([r["u_m_s"] for r in rows[:below]])
    dp = np.array([r["dp_pa"] for r in rows[:below]])
    (a, b), *_ = np.linalg.lstsq(np.stack([u, u * u], axis=1), dp, rcond=None)
    return float(2 * weight_pa / (a + math.sqrt(a * a + 4 * b * weight_pa))) if b > 0 else float(weight_pa / a)


def correlations(case, phi_interior: float, phi_mean: float, front_back: str) -> dict:
    """u_mf by Wen-Yu, Ergun (interior and mean solid fraction) and Eisfeld-Schnitzlein (the full slot's
    hydraulic diameter with walls; none periodic), m/s."""
    p, g = case.particles, case.gas
    args = (p.diameter, p.density, g.density, g.viscosity)
    out = {"wen_yu": wen_yu_minimum_fluidisation_velocity(*args),
           "ergun_interior": minimum_fluidisation_velocity(*args, 1 - phi_interior),
           "ergun_mean": minimum_fluidisation_velocity(*args, 1 - phi_mean)}
    dh = hydraulic_diameter(FULL_LENGTH, case.domain.thickness) if front_back == "walls" else math.inf
    out["eisfeld_schnitzlein_interior"] = eisfeld_schnitzlein_minimum_fluidisation_velocity(*args, 1 - phi_interior, dh)
    out["hydraulic_diameter_m"] = dh
    return out


def full_bed_correlations(run_dir: Path) -> dict:
    """The u_mf correlations of a settled full bed and the blasts' superficial velocities against them."""
    from tuyere.io.rundir import RunDir
    from tuyere.particles.checkpoint import load_state

    run = RunDir(run_dir)
    case = load_case(run.case_file, force=True)
    summary = run.summary()
    state = load_state(run.settled)
    d = case.domain
    phi_mean = float(state.solid_volume().sum() / (d.length * d.thickness * summary["bed_height_m"]))
    u_mf = correlations(case, summary["solid_fraction_bulk"], phi_mean, "walls" if case.walls.front_back else "periodic")
    flows = {"16 m3/h": 16 / 3600, "20 m3/h": 20 / 3600}
    blasts = {k: {"superficial_m_s": q / (d.length * d.thickness),
                  **{f"over_{n}": q / (d.length * d.thickness) / v for n, v in u_mf.items() if n != "hydraulic_diameter_m"}}
              for k, q in flows.items()}
    return {"run": str(run), "density": case.particles.density, "bed_height_m": summary["bed_height_m"],
            "solid_fraction_interior": summary["solid_fraction_bulk"], "solid_fraction_mean": phi_mean,
            "weight_per_area_pa": float(state.mass.sum() * (1 - case.gas.density / case.particles.density) * G
                                        / (d.length * d.thickness)),
            "u_mf_m_s": u_mf, "blasts": blasts}


def table(rep) -> str:
    s = rep["settled_shares"]
    lines = ["| U (m/s) | dp (kPa) | dp / (W'/A) | rise (mm) | rate (mm/s) | top (m) | front + back | floor |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |",
             f"| settled | 0 | 0 | 0 | — | {rep['bed']['top_m']:.4f} | {s['front_back']:.3f} | {s['floor']:.3f} |"]
    for r in rep["rows"]:
        lines.append(f"| {r['u_m_s']:.3g} | {r['dp_pa'] / 1e3:.3f} | {r['dp_over_weight']:.3f} | {r['rise_mm']:.2f} | "
                     f"{r['rise_rate_mm_s']:.2f} | {r['top_m']:.4f} | {r['shares']['front_back']:.3f} | "
                     f"{r['shares']['floor']:.3f} |")
    return "\n".join(lines)


def figure(out: Path, files) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    wen_yu = {}
    for f in files:
        rep = json.loads(Path(f).read_text())
        u = [r["u_m_s"] for r in rep["rows"]]
        label = f"{rep['front_back']}, rho_p {rep['density']:g}"
        a1.plot(u, [r["dp_over_weight"] for r in rep["rows"]], "o-", label=label)
        a2.plot(u, [r["rise_mm"] for r in rep["rows"]], "o-", label=label)
        wen_yu[rep["density"]] = rep["u_mf_m_s"]["wen_yu"]
    for ax in (a1, a2):
        for (density, v), ls in zip(sorted(wen_yu.items()), (":", (0, (1, 4)))):
            ax.axvline(v, ls=ls, color="grey", label=f"Wen-Yu u_mf, rho_p {density:g}")
        for flow, ls in ((16, "--"), (20, "-.")):  # Table A2's and the text's blast spread over the full slot
            ax.axvline(flow / 3600 / (FULL_LENGTH * rep["thickness_m"]), ls=ls, color="tab:red", lw=0.8,
                       label=f"{flow} m3/h over the slot")
    a1.axhline(1.0, color="k", lw=0.8)
    a1.set(xlabel="superficial velocity U (m/s)", ylabel="bed Δp / (W'/A)", title="pressure drop over the weight")
    a2.set(xlabel="superficial velocity U (m/s)", ylabel="centre-of-mass rise (mm)", title="the bed's rise")
    a1.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)


def main(argv) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--front-back", choices=("walls", "periodic"), default="walls")
    ap.add_argument("--width", type=float, default=0.0529, help="m [0.0529: 12 gas cells]")
    ap.add_argument("--density", type=float, default=1190.0, help="particle density, kg/m3 [the preset's 1190]")
    ap.add_argument("--velocities", default=DEFAULT_VELOCITIES, help="superficial velocities, m/s, comma-separated")
    ap.add_argument("--plateau", type=float, default=0.08, help="s per velocity [0.08]")
    ap.add_argument("--stop-rise", type=float, default=2.0, help="stop once the bed has risen this many d [2]")
    ap.add_argument("--json", type=Path, help="write the rows and figures here")
    ap.add_argument("--figure", type=Path, help="draw the JSON files given instead of running")
    ap.add_argument("--bed", type=Path, help="print the correlations of this settled run's bed instead of running")
    ap.add_argument("files", nargs="*")
    a = ap.parse_args(argv)
    if a.figure:
        figure(a.figure, a.files)
        return 0
    if a.bed:
        print(json.dumps(full_bed_correlations(a.bed), indent=1))
        return 0
    velocities = [float(v) for v in a.velocities.split(",")]
    case = section_case(a.front_back, a.width, a.density, velocities, a.plateau)
    t0 = time.perf_counter()
    state = cached_settled_bed(case, quiet=True)
    settle_s = time.perf_counter() - t0
    stats = bed_statistics(state, case)
    phi_mean = float(state.solid_volume().sum() / (case.domain.length * case.domain.thickness * stats["bed_height_m"]))
    print(f"{case.name}: {state.n_bodies} beads, bed {stats['bed_height_m']:.4f} m, solid fraction "
          f"{stats['solid_fraction_bulk']:.4f} (interior), {phi_mean:.4f} (mean); settle {settle_s:.0f} s",
          flush=True)
    rep = {"case": case.name, "front_back": a.front_back, "width_m": a.width, "thickness_m": case.domain.thickness,
           "density": a.density,
           "beads": state.n_bodies, "plateau_s": a.plateau,
           "bed": {"height_m": stats["bed_height_m"], "solid_fraction_interior": stats["solid_fraction_bulk"],
                   "solid_fraction_mean": phi_mean, "top_m": surface(state)},
           "settle_wall_s": settle_s}
    rep.update(run_ladder(case, state, a.stop_rise, log=lambda m: print(m, flush=True)))
    u_lift, k = lift_velocity(rep["rows"])
    rep["u_mf_m_s"] = {"lift": u_lift, "dp_line": dp_line_velocity(rep["rows"], k, rep["weight_per_area_pa"]),
                       **correlations(case, stats["solid_fraction_bulk"], phi_mean, a.front_back)}
    print(table(rep))
    print(f"W'/A = {rep['weight_per_area_pa']:.0f} Pa; u_mf (m/s): " +
          ", ".join(f"{k} {v:.3f}" if isinstance(v, float) else f"{k} {v}" for k, v in rep["u_mf_m_s"].items()))
    if a.json:
        a.json.write_text(json.dumps(rep, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
