"""The bed's force balance in a blast: the gas's lift on the whole bed, what the walls and the floor carry.

Usage: python validation/cold-model/force_balance.py RUN_DIR [--json]

For a run of spheres (`tuyere run`), at the settled bed and at each checkpoint of the blast (particles
with their contact springs and the gas, `checkpoint/particles_G.h5` + `gas_G.h5`), prints one row:

- ``gas``: the gas's vertical force on all the particles over their weight M g, by the case's own
  coupling law (`gas_force`: the drag K_i (u_i - v_i) with K_i of ``coupling.drag`` at the particle's
  eps_i and slip, and in model A with the pressure gradient force -V_i grad p, grad p = grad P + rho_g g
  the true gradient, so that it holds the buoyancy; in model B the drag K_i / eps_i and the buoyancy);
  the same for the particles above the tuyere's tip and 60 mm beyond it (``gas_column``) and the rest
  (``gas_rest``), each over its own weight;
- each wall's share of the weight, -F_y(wall) / (M g), from the contact law and the springs as they
  stand (`DEMSystem.wall_forces`): ``front_back`` (Janssen's share; negative: the walls hold the bed
  down), ``floor``, ``sides`` (left + right), ``tuyere``;
- ``residual`` = 1 - gas - walls - floor - sides - tuyere: the bed's net acceleration over g (0 at rest;
  the wall loads are the contact law's and the gas's the coupling law's, each evaluated once);
- ``lifted``: whether the gas carries the bed as a whole, gas + front_back + sides >= 1 with the floor
  carrying less than 2 % (the floor then holds nothing up; a bed that the gas lifts can hold no roof).

Then the time mean of ``gas`` over the run's frames in the morphology window (particle and gas
snapshots of the same time; no springs there, so no wall shares).

The gas force is evaluated with the gas state of the same instant (the force the particles feel in the
next coupling step); it mirrors step 4 of `tuyere.coupling.stepper.CoupledStepper.advance` for spheres.

Cost: ~10 s for a 0.15 s run of the cold model's 43 000 beads (one checkpoint, five frames).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from tuyere.case import load_case
from tuyere.constants import STANDARD_GRAVITY as G
from tuyere.coupling.drag import particle_drag_coefficient
from tuyere.coupling.exchange import face_maps, face_pressure_gradient, gas_velocity_at_particles
from tuyere.coupling.stepper import CoupledStepper
from tuyere.coupling.void_fraction import map_particles
from tuyere.gas import read_gas_snapshot
from tuyere.io.rundir import RunDir, read_json
from tuyere.io.snapshots import list_snapshots, read_particle_snapshot
from tuyere.particles.checkpoint import load_state

#: the column over the tuyere: x < tip + this, m (diagnose.py's least column)
COLUMN = 0.06
#: the floor carries less than this share of the weight: it holds nothing up
FLOOR_NOTHING = 0.02


def gas_force(stepper, position, radius, velocity, gas) -> np.ndarray:
    """(N, 3) force of the gas on each sphere, N: the coupling law of ``stepper``'s case on the gas state
    ``gas`` (its eps, face velocities and modified pressure)."""
    volume = 4.0 / 3.0 * np.pi * radius**3
    cmap = map_particles(position, radius, stepper.cells, method=stepper.method)
    maps = face_maps(position, radius, stepper.grid, method=stepper.method)
    eps_i = cmap.interpolate(gas.eps)
    u = gas_velocity_at_particles(maps, gas.u)
    slip = np.linalg.norm(u - velocity, axis=1)
    k = particle_drag_coefficient(stepper.law, eps_i, slip, radius, stepper.rho, stepper.mu)
    if stepper.formulation.drag_over_void_fraction:
        k = k / eps_i
    force = k[:, None] * (u - velocity)
    gravity = np.asarray(stepper.dem.gravity)
    if stepper.formulation.buoyancy:
        force -= volume[:, None] * stepper.rho * gravity
    elif stepper.pressure_force:
        grad = gas_velocity_at_particles(maps, face_pressure_gradient(stepper.grid, gas.p)) + stepper.rho * gravity
        force -= volume[:, None] * grad
    return force


def shares(stepper, state) -> dict:
    """Each wall group's share of the bed's weight (contact law, springs as they stand)."""
    loads = stepper.dem.wall_forces(state)
    weight = state.mass.sum() * G

    def share(*names):
        return float(sum(-loads[n][1] for n in names if n in loads) / weight)

    return {"front_back": share("front", "back"), "floor": share("floor"), "sides": share("left", "right"),
            "tuyere": share("tuyere")}


def lift_split(case, position, mass, force) -> dict:
    """The gas's vertical force over the weight: all, the column over the tuyere, the rest."""
    column = position[:, 0] < case.tuyere.protrusion + COLUMN
    out = {}
    for name, sel in (("gas", slice(None)), ("gas_column", column), ("gas_rest", ~column)):
        out[name] = float(force[sel, 1].sum() / (mass[sel].sum() * G))
    return out


def balance_row(case, stepper, state, gas) -> dict:
    row = {"time_s": 0.0 if gas is None else float(gas.time)}  # blast time (a state's counts the settle too)
    if gas is None:
        row.update(gas=0.0, gas_column=0.0, gas_rest=0.0)
    else:
        force = gas_force(stepper, state.position, state.radius, state.velocity, gas)
        row.update(lift_split(case, state.position, state.mass, force))
    row.update(shares(stepper, state))
    row["residual"] = 1 - row["gas"] - row["front_back"] - row["floor"] - row["sides"] - row["tuyere"]
    row["lifted"] = bool(row["gas"] + row["front_back"] + row["sides"] >= 1 and row["floor"] < FLOOR_NOTHING)
    return row


def force_balance(run_path: Path) -> dict:
    run = RunDir(Path(run_path))
    case = load_case(run.case_file, force=True)
    stepper = CoupledStepper(case)
    summary = run.summary()
    rows = []
    bed = Path(summary.get("settled_bed", ""))
    if bed.is_file():
        rows.append({"label": "settled", **balance_row(case, stepper, load_state(bed), None)})
    meta = read_json(run.checkpoint_meta) if run.checkpoint_meta.exists() else {}
    generations = sorted(int(p.stem.split("_")[1]) for p in run.checkpoint_dir.glob("particles_*.h5")
                         if p.stem.split("_")[1].isdigit())
    for g in generations:
        files = run.checkpoint_files(g)
        if not files["gas"].is_file():
            continue
        state, gas = load_state(files["particles"]), read_gas_snapshot(files["gas"], stepper.grid)
        rows.append({"label": f"checkpoint {g}", **balance_row(case, stepper, state, gas)})
    t0, t1 = case.morphology.window
    frames = []
    gas_files = {p.name.split("_")[1]: p for p in list_snapshots(run.path, "g")}
    for p in list_snapshots(run.path, "p"):
        snap = read_particle_snapshot(p)
        g = gas_files.get(p.name.split("_")[1])
        if g is None or not (t0 - 1e-9 <= snap["time"] <= t1 + 1e-9):
            continue
        gas = read_gas_snapshot(g, stepper.grid)
        mass = case.particles.density * 4.0 / 3.0 * np.pi * snap["radius"] ** 3
        force = gas_force(stepper, snap["position"], snap["radius"], snap["velocity"], gas)
        frames.append(lift_split(case, snap["position"], mass, force))
    mean = {k: float(np.mean([f[k] for f in frames])) for k in ("gas", "gas_column", "gas_rest")} if frames else None
    return {"run": str(run), "velocity_m_s": case.blast.velocity, "density": case.particles.density,
            "walls": case.walls.front_back, "rows": rows, "window_s": [t0, t1], "frames": len(frames),
            "window_mean": mean, "checkpoint_generation": meta.get("generation")}


def table(rep) -> str:
    head = ("| at | t (s) | gas / W | in the column | the rest | front + back | floor | sides | tuyere | "
            "residual | lifted |")
    lines = [head, "|" + " --- |" * 11]
    for r in rep["rows"]:
        lines.append(f"| {r['label']} | {r['time_s']:.3f} | {r['gas']:.3f} | {r['gas_column']:.3f} | "
                     f"{r['gas_rest']:.3f} | {r['front_back']:.3f} | {r['floor']:.3f} | {r['sides']:.3f} | "
                     f"{r['tuyere']:.3f} | {r['residual']:.3f} | {'yes' if r['lifted'] else 'no'} |")
    m = rep["window_mean"]
    if m:
        lines.append(f"\nwindow {rep['window_s']} s, {rep['frames']} frames: gas / W {m['gas']:.3f} (column "
                     f"{m['gas_column']:.3f}, rest {m['gas_rest']:.3f})")
    return "\n".join(lines)


def main(argv) -> int:
    as_json = "--json" in argv
    args = [a for a in argv if a != "--json"]
    rep = force_balance(Path(args[0]))
    print(json.dumps(rep) if as_json else table(rep))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
