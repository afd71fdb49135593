"""The cold-model isolation diagnostics of one run: where the bed's weight and the blast go.

Usage: python validation/cold-model/diagnose.py RUN_DIR [T0 T1] [--json]

Prints one JSON object with:
- ``void``: depth and height at P > 50 % and the best-matched level (the run's morphology.json);
- ``bed_pressure_drop_kPa``: the median over the window (summary.json's series);
- ``wall_loads_settled`` / ``wall_loads_end``: the share of the bed's weight each wall carries,
  from the contact law at the settled bed and at the run's last checkpoint (`DEMSystem.wall_forces`);
  front + back is Janssen's share; ``front_normal`` and ``back_normal`` their normal loads over the
  weight;
- ``gas_force_over_weight``: the gas's vertical force on the particles over their weight, by height
  band above the tuyere axis, over the void's column (x from the wall to the tip + 2 void depths, at
  least 60 mm) and over the rest of the bed, time-mean over the gas snapshots in [T0, T1] (default the
  morphology window). Per cell (model A, particles at rest): beta(eps, |u|) u_y + (1 - eps)(-dP/dy),
  P the modified pressure, against (1 - eps)(rho_p - rho_g) g;
- ``gas_up_the_void_column``: the fraction of the gas crossing the plane one void height above the axis
  that crosses it inside the void's column.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from tuyere.case import load_case
from tuyere.constants import STANDARD_GRAVITY as G
from tuyere.coupling.drag import gidaspow
from tuyere.gas.io import gas_fields_between
from tuyere.io import rundir
from tuyere.io.rundir import RunDir
from tuyere.particles import DEMSystem
from tuyere.particles.checkpoint import load_state


def wall_shares(case, state):
    """Each wall's share of the bed's weight, -F_y(wall) / (M g), and the front and back walls' normal
    loads |F_z| / (M g) (with the weight they carry, the friction they mobilise)."""
    loads = DEMSystem.from_case(case, case.dem.step).wall_forces(state)
    weight = state.mass.sum() * G
    out = {name: round(float(-f[1] / weight), 4) for name, f in loads.items()}
    for name in ("front", "back"):
        if name in loads:
            out[f"{name}_normal"] = round(float(abs(loads[name][2]) / weight), 3)
    return out


def gas_forces(run, case, t0, t1, column_x, bands):
    """Time-mean vertical gas force / weight in each band (column, rest), the time-mean upward superficial
    velocity per cell and the cell centres x, y (m); (None, None, None, None) without gas snapshots."""
    rho, mu, rho_p = case.gas.density, case.gas.viscosity, case.particles.density
    d = case.particles.diameter
    force = weight = up = 0.0
    n = 0
    for _, fields, h in gas_fields_between(run, t0, t1, ("u", "eps", "p")):
        u, e, p = fields["u"], fields["eps"], fields["p"]
        slip = np.linalg.norm(u, axis=-1)
        beta = np.where(e < 0.999, gidaspow(np.minimum(e, 0.999), slip, d, rho, mu), 0.0)
        dpdy = np.gradient(p, h[1], axis=1)
        force = force + beta * u[..., 1] + (1 - e) * (-dpdy)
        weight = weight + (1 - e) * (rho_p - rho) * G
        up = up + np.maximum(u[..., 1] * e, 0.0)
        n += 1
    if n == 0:
        return None, None, None, None
    nx, ny, _ = force.shape
    x = (np.arange(nx) + 0.5) * h[0]
    y = (np.arange(ny) + 0.5) * h[1]
    inside = x < column_x
    out = {}
    for lo, hi in bands:
        rows = (y >= case.tuyere.axis_height + lo) & (y < case.tuyere.axis_height + hi)
        ratio = {}
        for name, cols in (("column", inside), ("rest", ~inside)):
            w = weight[np.ix_(cols, rows)].sum()
            ratio[name] = round(float(force[np.ix_(cols, rows)].sum() / w), 3) if w > 0 else None
        out[f"{lo * 1000:.0f}-{hi * 1000:.0f} mm"] = ratio
    return out, up, x, y


def diagnose(run_path: Path, t0: float | None = None, t1: float | None = None) -> dict:
    """The diagnostics of the run at ``run_path`` over [t0, t1] s (default its morphology window)."""
    run = RunDir(Path(run_path))
    case = load_case(run.case_file, force=True)
    summary = run.summary()
    if t0 is None:
        t0, t1 = tuple(case.morphology.window)
    depth, height = summary.get("void_depth_mm_p50", 0.0), summary.get("void_height_mm_p50", 0.0)
    rep = {"run": str(run), "window_s": [t0, t1], "void_p50_mm": [depth, height],
           "best_level": summary.get("best_level"),
           "void_best_mm": [summary.get("void_depth_mm"), summary.get("void_height_mm")]}
    series = summary.get("bed_pressure_drop_pa")
    if series is None and run.checkpoint_meta.exists():  # a run stopped while blasting
        series = rundir.read_json(run.checkpoint_meta).get("pressure_drop")
    series = np.array(series or [[0.0, 0.0]], float)
    sel = (series[:, 0] >= t0 - 1e-9) & (series[:, 0] <= t1 + 1e-9)
    rep["bed_pressure_drop_kPa"] = round(float(np.median(series[sel, 1])) / 1000, 3) if sel.any() else None
    bed = Path(summary.get("settled_bed", ""))
    if bed.is_file():
        rep["wall_loads_settled"] = wall_shares(case, load_state(bed))
    ck = sorted(run.checkpoint_dir.glob("particles_*.h5"))
    if ck:
        state = load_state(ck[-1])
        rep["wall_loads_end"] = {"time_s": state.time, **wall_shares(case, state)}
    column_x = case.tuyere.protrusion + max(2e-3 * depth, 0.06)
    bands = [(-0.025, 0.025), (0.025, 0.075), (0.075, 0.15), (0.15, 0.3)]
    forces, up, x, y = gas_forces(run.path, case, t0, t1, column_x, bands)
    rep["column_x_m"] = column_x
    rep["gas_force_over_weight"] = forces
    if up is not None:
        row = int(np.searchsorted(y, case.tuyere.axis_height + max(1e-3 * height, 0.05)))
        total = up[:, row].sum()
        rep["gas_up_the_void_column"] = round(float(up[x < column_x, row].sum() / total), 3) if total > 0 else None
    return rep


def main(argv):
    as_json = "--json" in argv
    args = [a for a in argv if a != "--json"]
    window = (float(args[1]), float(args[2])) if len(args) >= 3 else ()
    rep = diagnose(Path(args[0]), *window)
    print(json.dumps(rep) if as_json else json.dumps(rep, indent=1))


if __name__ == "__main__":
    main(sys.argv[1:])
