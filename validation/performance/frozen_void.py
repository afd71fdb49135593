"""The gas alone on a run's frozen void: does a large step reach the small step's steady jet?

Takes the gas volume fraction of one gas frame of a run (``RUN/gas/g_NNNNNN.h5``),
freezes it, puts Ergun's drag of the case's mean sphere where ε < 0.8, and blows
the case's blast into it from rest for ``--time`` seconds at each Courant number
(equal steps to each 10 ms sample). Printed per sample: the bed pressure drop,
the largest |w| and |v| of the cell velocities in the void (ε > 0.9, below
y = 30 cells, past the tip) and the median ν_t there. A jet that settles reads
the same at every Courant number; docs/gas.md ("The correctors at large Courant
numbers") has the cold model's.

    python validation/performance/frozen_void.py FRAME.h5 [--case cold-model] [--courant 1,4,20]
        [--time 0.1] [--set KEY=VALUE ...]

The cold model's frame there: `tuyere run cold-model --bed BED.h5 --set walls.front_back=false
--set time.end=0.4 --out runs/per4` from the walled bed with its walls dropped
(validation/cold-model/drop_front_back.py), frame 30 (0.3 s).
"""

from __future__ import annotations

import argparse
import json
import time

import h5py
import numpy as np

from tuyere.case import load_case
from tuyere.gas import GasGrid, GasSolver


def blow(case, void_fraction, end: float) -> dict:
    """Steps the gas of ``case`` on the frozen ``void_fraction`` to ``end``; the samples and the steps."""
    grid = GasGrid.from_case(case)
    solver = GasSolver(grid, case)
    e = void_fraction
    d, mu, rho = case.particles.diameter, case.gas.viscosity, case.gas.density
    state = solver.initial_state(e)
    void = e > 0.9
    void[:, 30:, :] = False
    tip = int(np.argwhere(grid.inlet)[:, 0].min())
    void[:tip] = False
    rows, steps, cpu = [], 0, time.process_time()
    for t_sample in np.round(np.arange(0.01, end + 1e-9, 0.01), 6):
        while state.time < t_sample - 1e-12:
            left = t_sample - state.time
            dt = left / np.ceil(left / min(solver.time_step(state), left) - 1e-9)
            speed = np.linalg.norm(state.cell_velocity(), axis=-1)
            beta = 150 * (1 - e) ** 2 * mu / (e * d * d) + 1.75 * (1 - e) * rho * speed / d
            state = solver.step(state, dt, sink_coefficient=np.where(e < 0.8, beta, 0.0))
            steps += 1
        u = state.cell_velocity()
        rows.append({"t": float(t_sample), "pressure_drop_pa": round(solver.pressure_drop(state), 2),
                     "w_max": round(float(np.abs(u[..., 2][void]).max()), 3),
                     "v_max": round(float(np.abs(u[..., 1][void]).max()), 3),
                     "nu_t_median": float(np.median(state.nu_t[void]))})
    return {"steps": steps, "cpu_s": round(time.process_time() - cpu, 1), "void_cells": int(void.sum()),
            "samples": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("frame")
    ap.add_argument("--case", default="cold-model")
    ap.add_argument("--courant", default="1,4,20")
    ap.add_argument("--time", type=float, default=0.1, help="blast time, s")
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="case overrides, KEY=VALUE")
    args = ap.parse_args()
    with h5py.File(args.frame, "r") as f:
        e = f["eps"][...]
    out = {"frame": args.frame, "overrides": args.overrides, "runs": {}}
    for c in (float(x) for x in args.courant.split(",")):
        case = load_case(args.case, [*args.overrides, f"gas.courant={c}"])
        out["runs"][f"{c:g}"] = blow(case, e, args.time)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
