"""Hagen–Poiseuille flow in a staircased round pipe: the flow rate's error against the cell size.

The gas solver's fully developed laminar flow in a pipe of radius R along x (one periodic cell in
x, the cells outside R blocked by a `Pipe`, driven by a body force G = -dp/dx, ρ = 1 kg/m³,
μ = 1e-3 Pa s; `tests/test_gas_solids.py::periodic_pipe`) against Q = π R⁴ G / (8 μ), at R/h from
4 to 64, each over 12 positions of the axis within a cell. Prints the mean, the
RMS and the range of Q_h/Q - 1 over the positions, and the observed order of the RMS between
successive sizes (docs/gas.md, "Solids and shaped inlets").

    NUMBA_NUM_THREADS=1 python validation/gas-solids/hagen_poiseuille.py
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))
from test_gas_solids import MU, POSITIONS, R, periodic_pipe


def main():
    exact = np.pi * R**4 / (8 * MU)
    last = None
    print("| R/h | cells across the box | mean | RMS | range | observed order (RMS) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for n in (4, 8, 16, 32, 64):
        t0 = time.perf_counter()
        err = []
        for pos in POSITIONS:
            grid, u = periodic_pipe(n, pos)
            err.append(u.sum() * grid.face_area(0) / exact - 1)
        err = np.array(err)
        rms = float(np.sqrt(np.mean(err**2)))
        order = f"{np.log2(last / rms):.2f}" if last else "—"
        print(f"| {n} | {grid.shape[1]} | {err.mean():+.3%} | {rms:.3%} | {err.min():+.3%} to {err.max():+.3%} | "
              f"{order} |  ({time.perf_counter() - t0:.0f} s)", flush=True)
        last = rms


if __name__ == "__main__":
    main()
