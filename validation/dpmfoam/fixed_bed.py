#!/usr/bin/env python3
"""A fixed bed's pressure gradient in both codes, against Ergun and Eisfeld & Schnitzlein's wall-corrected Ergun.

The cut-down slot (100 x 200 x 17.7 mm, walls all round) with its settled bed, air through the whole floor
at a superficial velocity U below minimum fluidisation, so that the bed stays put and its pressure
gradient is the packed bed's alone (no jet, no spreading, no void):

    python validation/dpmfoam/fixed_bed.py tuyere runs/cut-bed/settled.h5 [--velocity 0.5] [--cells 23,45,4]
        [--mapping divided|centre] [--time 0.04]
    python validation/dpmfoam/fixed_bed.py dpmfoam RUN_DIR [--window 0.02:0.04]

``tuyere`` runs tuyere-cutdown.toml's case (model B, laminar, Gidaspow's pair) from the bed, blown through
a floor inlet grid of ``--cells`` (tests/test_coupling_bed.py builds one the same way) for ``--time`` s;
``dpmfoam`` reads a DPMFoam run of ``INLET=floor validation/dpmfoam/run.sh`` (make_mesh.py --floor-inlet:
the jet case's blocks and cells, the floor the inlet): its ``inletPressure`` series and the last time
folder's ``p`` (kinematic, times rho_g; the gas's hydrostatic rho_g g y added back, as tuyere's modified
pressure has it taken out) and the particles' ``positions``.

Prints one JSON object per code: the inlet pressure (the floor's, median over the last half of the run or
the window), Pa; the bed's height (99th percentile of y + r) and mean void fraction e = 1 - N V_p /
(W T H); the mean gas fraction of the grid's cells in the bed's interior by layer through the thickness;
tuyere's largest sphere displacement over the run (mm); the interior gradient (least squares of the horizontally averaged pressure over the rows with
centres 15 mm above the floor to 15 mm below the surface), Pa/m; and beside it Ergun's and Eisfeld &
Schnitzlein's gradients (`tuyere.similarity.eisfeld_schnitzlein_gradient`, Chem. Eng. Sci. 56 (2001)
4321) at that e and U, the latter with the slot's hydraulic diameter (30.1 mm) and with none.

Cost here (2026-12-24, shared machine, load 6-10): tuyere ~20 s (6000 spheres, 0.04 s, one numba thread);
DPMFoam's run (0.01 s settle + 0.04 s blast) 2-4 min, this script's reading a second.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from gas_paths import _internal_field, block_cells  # noqa: E402
from to_tuyere import read_positions, time_dirs  # noqa: E402

WIDTH, THICKNESS, D = 0.1, 0.0177, 0.0035
MARGIN = 0.015
G = 9.80665


def correlations(u, e, rho_g, mu) -> dict:
    from tuyere.similarity import eisfeld_schnitzlein_gradient, hydraulic_diameter

    dh = hydraulic_diameter(WIDTH, THICKNESS)
    ergun = 150 * (1 - e) ** 2 * mu * u / (e**3 * D**2) + 1.75 * (1 - e) * rho_g * u**2 / (e**3 * D)
    return {"ergun_pa_m": ergun, "eisfeld_schnitzlein_pa_m": eisfeld_schnitzlein_gradient(u, D, rho_g, mu, e, dh),
            "eisfeld_schnitzlein_unbounded_pa_m": eisfeld_schnitzlein_gradient(u, D, rho_g, mu, e, math.inf),
            "hydraulic_diameter_m": dh}


def interior_gradient(y, p, top) -> float:
    """-dp/dy (Pa/m) of the row means p at row heights y (m) between MARGIN and top - MARGIN."""
    sel = (y > MARGIN) & (y < top - MARGIN)
    return float(-np.polyfit(y[sel], p[sel], 1)[0])


def layers(z, y, eps, top) -> dict:
    """The mean gas fraction of the cells in the bed's interior (centres MARGIN above the floor to MARGIN
    under the surface) by layer through the thickness, keyed by the layer's centre z (mm)."""
    sel = (y > MARGIN) & (y < top - MARGIN)
    zs = np.round(z[sel], 7)
    return {f"{1e3 * v:.2f}": float(eps[sel][zs == v].mean()) for v in np.unique(zs)}


def bed_figures(position, radius) -> tuple[float, float]:
    top = float(np.percentile(position[:, 1] + radius, 99))
    solid = float((4.0 / 3.0 * np.pi * radius**3).sum() / (WIDTH * THICKNESS * top))
    return top, 1 - solid


def tuyere_side(bed: Path, u: float, cells, mapping: str, t_end: float) -> dict:
    from tuyere.case import load_case
    from tuyere.coupling.stepper import CoupledStepper
    from tuyere.gas import GasGrid
    from tuyere.runner import load_bed

    case = load_case(HERE / "tuyere-cutdown.toml", [f"blast.velocity={u}", f"gas.cells={list(cells)}",
                                                   f"coupling.void_fraction='{mapping}'", "blast.ramp_time=0.005",
                                                   f"time.end={t_end}", f"morphology.window=[0,{t_end}]"])
    nx, ny, nz = cells
    floor = np.zeros((nx, ny + 1, nz), bool)
    floor[:, 0, :] = True
    grid = GasGrid.box((WIDTH, case.domain.height, THICKNESS), cells, bc=("wall", ("wall", "outlet"), "wall"),
                       inlet_axis=1, inlet=floor)
    stepper = CoupledStepper(case, grid=grid)
    state = load_bed(case, bed)
    top, e = bed_figures(state.position, state.radius)
    start = state.position[np.argsort(state.ids)].copy()
    gas = stepper.initial_gas(state)
    series = []
    while gas.time < t_end - 1e-9:
        gas = stepper.advance(state, gas)
        series.append((gas.time, stepper.gas.pressure_drop(gas)))
    s = np.array(series)
    y = grid.centres()[1]
    p = gas.p.mean(axis=(0, 2))
    _, yc, zc = np.meshgrid(*grid.centres(), indexing="ij")
    return {"code": "tuyere", "bed": str(bed), "cells": list(cells), "mapping": mapping, "velocity_m_s": u,
            "inlet_dp_pa": float(np.median(s[s[:, 0] >= 0.5 * t_end, 1])), "bed_height_m": top, "void_fraction": e,
            "gradient_pa_m": interior_gradient(y, p, top),
            "void_fraction_layers": layers(zc.ravel(), yc.ravel(), gas.eps.ravel(), top),
            "moved_max_mm": float(1e3 * np.linalg.norm(state.position[np.argsort(state.ids)] - start, axis=1).max()),
            **correlations(u, e, case.gas.density, case.gas.viscosity)}


def dpmfoam_side(run: Path, window, rho_g: float, mu: float) -> dict:
    start = float((run / "blast_start").read_text().split()[0])
    rows = []
    for f in sorted((run / "postProcessing" / "inletPressure").glob("*/surfaceFieldValue.dat")):
        rows += [line.split() for line in f.read_text().splitlines() if line.strip() and not line.startswith("#")]
    s = np.array(rows, float)
    t = s[:, 0] - start
    t0, t1 = window if window else (0.5 * t.max(), t.max())
    inw = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    last = [d for tt, d in time_dirs(run) if (d / "p").is_file()][-1]
    c, _ = block_cells(run / "system" / "blockMeshDict")
    p = _internal_field(last / "p") * rho_g + rho_g * G * c[:, 1]
    ys = np.round(c[:, 1], 7)
    levels = np.unique(ys)
    prow = np.array([p[ys == v].mean() for v in levels])
    pos = read_positions(last / "lagrangian" / "kinematicCloud" / "positions")
    top, e = bed_figures(pos, np.full(len(pos), D / 2))
    # flowIn's columns: time, alphaPhi (the gas's volume flow, m3/s), phi
    u = float(np.median(np.abs(np.array([line.split() for line in _flow_lines(run)], float)[:, 1]))) / (WIDTH * THICKNESS)
    return {"code": "DPMFoam", "run": str(run), "time_s": float(last.name) - start, "velocity_m_s": u,
            "inlet_dp_pa": float(np.median(s[inw, 1]) * rho_g), "bed_height_m": top, "void_fraction": e,
            "gradient_pa_m": interior_gradient(levels, prow, top),
            "void_fraction_layers": layers(c[:, 2], c[:, 1], _internal_field(last / "alpha.air"), top),
            **correlations(u, e, rho_g, mu)}


def _flow_lines(run: Path):
    """The flowIn rows (time, alphaPhi, phi) of the blast."""
    for f in sorted((run / "postProcessing" / "flowIn").glob("*/surfaceFieldValue.dat")):
        yield from (line for line in f.read_text().splitlines() if line.strip() and not line.startswith("#"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("code", choices=("tuyere", "dpmfoam"))
    ap.add_argument("path", type=Path, help="tuyere: the settled bed (HDF5); dpmfoam: the run directory")
    ap.add_argument("--velocity", type=float, default=0.5, help="superficial, m/s [0.5] (tuyere)")
    ap.add_argument("--cells", default="23,45,4", help="gas cells (tuyere) [23,45,4]")
    ap.add_argument("--mapping", default="divided", choices=("divided", "centre"), help="tuyere's void fraction")
    ap.add_argument("--time", type=float, default=0.04, help="s of flow (tuyere) [0.04]")
    ap.add_argument("--window", help="T0:T1 after the blast's start (dpmfoam) [its last half]")
    a = ap.parse_args(argv)
    if a.code == "tuyere":
        rep = tuyere_side(a.path, a.velocity, [int(c) for c in a.cells.split(",")], a.mapping, a.time)
    else:
        window = tuple(float(x) for x in a.window.split(":")) if a.window else None
        rep = dpmfoam_side(a.path, window, 1.23, 1.78e-5)
    print(json.dumps(rep))
    return 0


if __name__ == "__main__":
    sys.exit(main())
