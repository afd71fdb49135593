"""The gas step's time error on a case's own grid and jet: a frozen bed whose void breathes.

`tests/test_gas_transient.py` measures it on `tiny`; this runs the same measure
on any preset's grid, tip and blast (the cold model's 4.4 mm cells and 56.6 m/s
jet by default): ε 1 − φ in the bed up to the settled bed's height, 1 above and
in a void of radius R (1 + 0.5 sin 2πt/T) at the tip, T = 0.1 s, with tanh edges
three cells wide; the Ergun coefficient of the preset's spheres everywhere; the
blast ramped over 20 ms, the preset's turbulence model. The gas is stepped at
each Courant number in equal steps that land on the samples (0.05-0.15 s, every
10 ms), and the bed pressure drop and the outflow are compared with the
Courant-1 history. A first-order scheme with an error a·C at Courant C differs
from Courant 1 by a, 3a and 19a at Courant 2, 4 and 20.

It prints one JSON object: steps per run, and per Courant number the largest
difference from Courant 1 of the pressure drop and of the outflow over their
peaks.

    python validation/performance/courant.py [--case cold-model] [--courant 1,2,4,20]
        [--radius 0.02] [--solid-fraction 0.563] [--bed-height 0.385] [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from tuyere.case import load_case
from tuyere.gas import GasGrid, GasSolver

PERIOD = 0.1
SAMPLES = np.round(np.arange(0.05, 0.1501, 0.01), 6)


def breathing_bed(grid, case, t, radius, solid, height):
    """ε: 1 − ``solid`` in the bed (top at ``height``), 1 above and in a void of radius
    ``radius`` (1 + 0.5 sin 2πt/T) at the tip, with tanh edges three cells wide."""
    xc, yc = grid.centres()[:2]
    X, Y = np.meshgrid(xc, yc, indexing="ij")
    width = 3 * max(grid.spacing[:2])
    r = radius * (1 + 0.5 * np.sin(2 * np.pi * t / PERIOD))
    bed = 0.5 * (1 - np.tanh((Y - height) / width))
    void = 0.5 * (1 - np.tanh((np.hypot(X - case.tuyere.protrusion, Y - case.tuyere.axis_height) - r) / width))
    return np.broadcast_to((1.0 - solid * bed * (1 - void))[..., None], grid.shape).copy()


def ergun_coefficient(case, e, state):
    """β_Ergun of the case's mean sphere everywhere, kg/m³/s (as in tests/test_gas_transient.py)."""
    d, mu, rho = case.particles.diameter, case.gas.viscosity, case.gas.density
    speed = np.linalg.norm(state.cell_velocity(), axis=-1)
    return 150 * (1 - e) ** 2 * mu / (e * d * d) + 1.75 * (1 - e) * rho * speed / d


def history(case_name, courant, radius, solid, height, overrides=()):
    """Bed pressure drop (Pa) and outlet mass flow (kg/s) at SAMPLES; steps taken."""
    case = load_case(case_name, [*overrides, f"gas.courant={courant}", "blast.ramp_time=0.02"])
    grid = GasGrid.from_case(case)
    solver = GasSolver(grid, case)
    state = solver.initial_state(breathing_bed(grid, case, 0.0, radius, solid, height))
    out, steps = [], 0
    for t_sample in SAMPLES:
        while state.time < t_sample - 1e-12:
            left = t_sample - state.time
            dt = left / np.ceil(left / min(solver.time_step(state), left) - 1e-9)
            e = breathing_bed(grid, case, state.time + dt, radius, solid, height)
            state = solver.step(state, dt, void_fraction=e, sink_coefficient=ergun_coefficient(case, e, state))
            steps += 1
        out.append((solver.pressure_drop(state), solver.mass_flow(state)["outlet_kg_s"]))
    return np.array(out), steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="cold-model")
    ap.add_argument("--courant", default="1,2,4,20")
    ap.add_argument("--radius", type=float, default=0.02, help="mean void radius, m")
    ap.add_argument("--solid-fraction", type=float, default=0.563)
    ap.add_argument("--bed-height", type=float, default=0.385, help="m")
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="case overrides, KEY=VALUE")
    args = ap.parse_args()
    numbers = [float(c) for c in args.courant.split(",")]
    runs = {}
    for c in numbers:
        t0 = time.process_time()
        runs[c] = history(args.case, c, args.radius, args.solid_fraction, args.bed_height, args.overrides)
        runs[c] = (*runs[c], time.process_time() - t0)
    ref = runs[numbers[0]][0]
    scale = np.abs(ref).max(axis=0)
    result = {"case": args.case, "overrides": args.overrides, "reference_courant": numbers[0], "peak_pressure_drop_pa": scale[0],
              "peak_outflow_kg_s": scale[1],
              "runs": {f"{c:g}": {"steps": runs[c][1], "cpu_s": round(runs[c][2], 1),
                                  "pressure_drop_error": float(np.abs(runs[c][0] - ref).max(axis=0)[0] / scale[0]),
                                  "outflow_error": float(np.abs(runs[c][0] - ref).max(axis=0)[1] / scale[1]),
                                  "pressure_drop_pa": runs[c][0][:, 0].round(3).tolist()}
                       for c in numbers}}
    print(json.dumps(result))


if __name__ == "__main__":
    main()
