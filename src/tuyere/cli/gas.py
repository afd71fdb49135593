"""``tuyere bench cfd``: the gas solver on the paper-slot grid with a frozen bed."""

from __future__ import annotations

import time
import warnings

import click
import numpy as np

from tuyere.cli.options import emit, json_option, set_option
from tuyere.errors import CaseError, TuyereWarning


def frozen_bed_void_fraction(grid, height: float, void_fraction: float = 0.4) -> np.ndarray:
    """ε = ``void_fraction`` in cells whose centre lies below ``height``, 1 above (the tuyere stays blocked)."""
    yc = grid.centres()[1]
    return np.broadcast_to(np.where(yc < height, void_fraction, 1.0)[None, :, None], grid.shape).copy()


def ergun_coefficient(case, e, cell_velocity) -> np.ndarray:
    """β_Ergun of docs/design.md §5 where ε < 0.8, kg/m³/s: the frozen bed's drag coefficient on the gas."""
    d, mu, rho = case.particles.diameter, case.gas.viscosity, case.gas.density
    speed = np.linalg.norm(cell_velocity, axis=-1)
    beta = 150 * (1 - e) ** 2 * mu / (e * d * d) + 1.75 * (1 - e) * rho * speed / d
    return np.where(e < 0.8, beta, 0.0)


def cfd_bench(case, steps: int, bed_height: float):
    """Step the gas of ``case`` over a frozen bed: 20 untimed steps, then ``steps`` timed ones.

    Returns the bench's figures (the fields of ``tuyere bench cfd``) and the last state.
    Raises `CaseError` for a bed height outside the domain.
    """
    from tuyere.gas import GasGrid, GasSolver

    if not 0 <= bed_height <= case.domain.height:
        raise CaseError(f"--bed-height {bed_height}: a height in [0, domain.height = {case.domain.height:g}] m expected")
    grid = GasGrid.from_case(case)
    solver = GasSolver(grid, case)
    e = frozen_bed_void_fraction(grid, bed_height)
    state = solver.initial_state(e)

    def advance(state):
        dt = solver.time_step(state)
        return solver.step(state, dt, sink_coefficient=ergun_coefficient(case, e, state.cell_velocity())), dt

    for _ in range(20):
        state, _ = advance(state)
    t0, sim0 = time.perf_counter(), state.time
    dts = []
    for _ in range(steps):
        state, dt = advance(state)
        dts.append(dt)
    wall = time.perf_counter() - t0
    sim = state.time - sim0
    m = solver.mass_flow(state)
    out = {
        "case": case.name, "cells": grid.cells, "grid": list(grid.shape), "steps": steps,
        "dt_s": float(np.mean(dts)), "courant": solver.courant, "wall_s": wall,
        "wall_s_per_simulated_s": wall / sim, "simulated_s": sim,
        "pressure_drop_pa": solver.pressure_drop(state), "inlet_kg_s": m["inlet_kg_s"], "outlet_kg_s": m["outlet_kg_s"],
    }
    return out, state


def floor_pressure(state) -> float:
    """Pressure of the far-side floor cell (the last column, the floor row, the middle of z), Pa: the
    bed's pressure drop away from the jet, where `tuyere.openfoam`'s probe reads the peer's."""
    return float(state.p[-1, 0, state.p.shape[2] // 2])


def with_peer(out: dict, case, state, bed_height: float, directory=None) -> dict:
    """``out`` with the peer's figures beside it (`tuyere.openfoam.peer_fields`) over the same
    simulated window, or ``out`` unchanged and a warning when OpenFOAM is not installed."""
    from tuyere import openfoam

    missing = openfoam.missing_programs()
    if missing:
        warnings.warn(f"--peer: {', '.join(missing)} not found on PATH; the bench runs without its peer",
                      TuyereWarning, stacklevel=2)
        return out
    end = state.time
    peer = openfoam.peer_fields(case, bed_height=bed_height, start=end - out["simulated_s"], end=end,
                                rate=out["wall_s_per_simulated_s"], directory=directory)
    return {**out, "floor_pressure_pa": floor_pressure(state), **peer}


@click.command("cfd")
@click.option("--case", "case_name", default="paper-slot", show_default=True, help="Preset or case file.")
@click.option("--steps", default=200, type=click.IntRange(min=1), show_default=True,
              help="Timed gas steps (after 20 untimed warm-up steps).")
@click.option("--bed-height", default=3.5, show_default=True, help="Top of the frozen bed (ε = 0.4), m.")
@click.option("--peer", is_flag=True,
              help="Then run OpenFOAM's pimpleFoam on the same case and window (tuyere.openfoam) and report "
                   "its rate and speed_ratio (minutes); without OpenFOAM a warning and no peer fields.")
@set_option
@json_option
def bench_cfd(case_name, steps, bed_height, peer, overrides, as_json):
    """Time the gas solver: frozen bed, full blast, steps at the largest stable dt."""
    from tuyere.case import load_case

    case = load_case(case_name, overrides)
    out, state = cfd_bench(case, steps, bed_height)
    if peer:
        out = with_peer(out, case, state, bed_height)
    emit(out, as_json)
