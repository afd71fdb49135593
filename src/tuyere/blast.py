"""The blast: the coupled run from a settled bed, with frames and checkpoints.

Blast time t starts at 0 when the gas is switched on. Every
``time.frame_interval`` the particles (``snapshots/p_NNNNNN.h5``) and the gas
(``gas/g_NNNNNN.h5``) are written; every ``time.checkpoint_interval`` (and on
Ctrl-C) a checkpoint: ``checkpoint/particles_G.h5`` + ``checkpoint/gas_G.h5``
of generation G, with ``checkpoint/solver_G.h5`` (the gas solver's state that
outlives a step, `GasSolver.solver_state`), then ``checkpoint/checkpoint.json``
naming G and the SHA-256 of each file (written last, atomically), so that a
kill at any moment leaves a consistent set and a damaged file is refused on
resume. A resumed run is the run that was not stopped, bit for bit.

The blast's mesh walls are the case's of ``during`` "always" or "blast": where they differ from the
settle's (a plug removed at the blast's start), the settled bed's near-triangle list and its springs
are dropped before the first step (`DEMSystem.drop_mesh_contacts`); a resume keeps the blast's own.

With the case's ``[flow]``, a flow event (`tuyere.particles.flow`: the discharge, then the feed) follows
every ``flow.every``-th coupling step; the checkpoint carries its counters (``checkpoint.json``'s ``flow``)
and the summary its accounting.
"""

from __future__ import annotations

import math
import time
import warnings
from pathlib import Path

import h5py
import numpy as np

from tuyere.coupling.stepper import CoupledStepper
from tuyere.errors import CaseError, TuyereWarning
from tuyere.gas import read_gas_snapshot, write_gas_snapshot
from tuyere.io import rundir
from tuyere.io.rundir import RunDir
from tuyere.io.snapshots import snapshot_path, write_particle_snapshot
from tuyere.particles import load_state, save_state
from tuyere.particles.mesh import stages_differ
from tuyere.progress import SimProgress


def frame_step(n_max: int, n_left: int) -> int:
    """DEM steps of the next gas step: at most ``n_max``, the ``n_left`` to the next frame in equal steps.

    Cutting only the last step (34, 34, ..., 2) gives the gas a sliver step, whose
    pressure must remove the step's divergence in a fraction of the usual time:
    the frames of the `tiny` demo then read bed pressure drops down to -156 kPa
    against its ~4 kPa (docs/coupling.md).
    """
    n_left = max(1, n_left)
    return math.ceil(n_left / math.ceil(n_left / max(1, n_max)))


def _frame_times(case) -> np.ndarray:
    dt = case.time.frame_interval
    return np.arange(0.0, case.time.end + 0.5 * dt, dt)


class BlastRun:
    """The blast of one case into one run directory."""

    def __init__(self, case, run_dir: Path):
        self.case, self.run_dir = case, Path(run_dir)
        self.layout = RunDir(run_dir)
        self.meta_file = self.layout.checkpoint_meta
        self.frames = _frame_times(case)
        self.stepper = CoupledStepper(case, on_diverge=self._save_diverged_gas)
        self.flow = None  # the case's discharge and feed (`tuyere.particles.flow`), set up by `run`
        self.meta = {"generation": 0, "frame": 0, "pressure_drop": [], "wall_s": 0.0, "coupling_steps": 0,
                     "exchange_to_gas": [0.0] * 3, "exchange_to_particles": [0.0] * 3}

    # ------------------------------------------------------------ checkpoints
    def _save_diverged_gas(self, gas_state) -> None:
        write_gas_snapshot(self.layout.last_good_gas, self.stepper.grid, gas_state)

    def checkpoint(self, particles, gas) -> None:
        g = self.meta["generation"] + 1
        files = self.layout.checkpoint_files(g)
        save_state(files["particles"], particles)
        write_gas_snapshot(files["gas"], self.stepper.grid, gas)
        self._save_solver(files["solver"])
        self.meta["generation"] = g
        self.meta["exchange_to_gas"] = self.stepper.exchange.to_gas.tolist()
        self.meta["exchange_to_particles"] = self.stepper.exchange.to_particles.tolist()
        if self.flow is not None:
            self.meta["flow"] = self.flow.counters.to_dict()
        self.meta["sha256"] = {p.name: rundir.file_sha256(p) for p in files.values()}
        rundir.write_json_atomic(self.meta_file, {**self.meta, "time": gas.time})
        for old in self.layout.checkpoint_files(g - 1).values():
            old.unlink(missing_ok=True)

    def _save_solver(self, path: Path) -> None:
        state = self.stepper.gas.solver_state()
        with rundir.h5_atomic(path) as f:
            if state["amg_matrix"] is not None:
                f.create_dataset("amg_matrix", data=state["amg_matrix"])
            f.create_dataset("amg_iters", data=np.array(state["amg_iters"], float).reshape(-1, 2))

    def _restore_solver(self, path: Path) -> None:
        try:
            with h5py.File(path, "r") as f:
                matrix = f["amg_matrix"][...] if "amg_matrix" in f else None
                iters = f["amg_iters"][...]
        except (OSError, KeyError, ValueError) as err:
            raise CaseError(f"{path}: not a readable solver state ({err})") from None
        if iters.ndim != 2 or iters.shape[1] != 2:
            raise CaseError(f"{path}: amg_iters of shape {iters.shape}, (n, 2) expected")
        try:
            self.stepper.gas.restore_solver_state(matrix, iters.tolist())
        except ValueError as err:
            raise CaseError(f"{path}: {err}") from None

    def restore(self):
        """Particles and gas of the last checkpoint (None, None if there is none).

        Raises `CaseError` naming the file for a checkpoint that is damaged
        (its SHA-256 differs from checkpoint.json's) or not of this case. A
        checkpoint of an older tuyere (no SHA-256, no solver state) is taken
        with a warning: unverified, and the resumed run is not bit for bit.
        """
        meta = rundir.read_json(self.meta_file)
        if not meta:
            return None, None
        try:
            g = int(meta["generation"])
            sums = meta.get("sha256")
            sums = None if sums is None else dict(sums)
            to_gas, to_particles = (np.array(meta[k], float).reshape(3)
                                    for k in ("exchange_to_gas", "exchange_to_particles"))
        except (KeyError, TypeError, ValueError) as err:
            raise CaseError(f"{self.meta_file}: damaged ({type(err).__name__}: {err})") from None
        files = self.layout.checkpoint_files(g)
        if sums is None:
            del files["solver"]
            warnings.warn(f"{self.meta_file}: a checkpoint of an older tuyere, without checksums or the gas "
                          "solver's state: resumed unverified, and not bit for bit", TuyereWarning, stacklevel=2)
        for path in files.values():
            if not path.is_file():
                raise CaseError(f"{path}: missing; checkpoint.json names generation {g}")
            if sums is not None and rundir.file_sha256(path) != sums.get(path.name):
                raise CaseError(f"{path}: damaged (its SHA-256 differs from the one in checkpoint.json)")
        particles = load_state(files["particles"])
        count = RunDir(self.run_dir).summary().get("particles", particles.n_bodies)
        if "flow" in meta:  # the bed the discharge and the feed left
            f = meta["flow"]
            count = f["initial"] + f["fed"] - f["discharged"]
        if particles.n_bodies != count:
            raise CaseError(f"{files['particles']}: {particles.n_bodies} particles, the run's bed has {count}")
        n_walls = len(self.stepper.dem.walls)
        if particles.wall_shear.shape[1] != n_walls:
            raise CaseError(f"{files['particles']}: a state with {particles.wall_shear.shape[1]} walls, "
                            f"the case has {n_walls}")
        gas = read_gas_snapshot(files["gas"], self.stepper.grid)
        if "solver" in files:
            self._restore_solver(files["solver"])
        self.meta.update({k: v for k, v in meta.items() if k != "time"})
        self.stepper.exchange.to_gas[:] = to_gas
        self.stepper.exchange.to_particles[:] = to_particles
        return particles, gas

    # ------------------------------------------------------------ frames
    def write_frame(self, particles, gas) -> None:
        i = self.meta["frame"]
        if self.flow is not None:  # [t s, N, kg fed, kg discharged] at each frame
            c = self.flow.counters
            self.meta.setdefault("flow_frames", []).append([gas.time, particles.n_bodies, c.fed_kg, c.discharged_kg])
        write_particle_snapshot(snapshot_path(self.run_dir, i, "p"), time=gas.time, step=particles.step,
                                position=particles.position, velocity=particles.velocity, radius=particles.radius,
                                body=particles.body, bodies=particles.bodies)
        write_gas_snapshot(snapshot_path(self.run_dir, i, "g"), self.stepper.grid, gas)
        self.meta["pressure_drop"].append([gas.time, float(self.stepper.gas.pressure_drop(gas))])
        self.meta["frame"] = i + 1

    # ------------------------------------------------------------ the loop
    def run(self, particles, gas=None, *, quiet: bool = False, flag=None) -> dict:
        """Blast from ``particles`` (and ``gas``, when resuming) to ``time.end``."""
        case = self.case
        if case.flow is not None:
            from tuyere.particles.flow import BedFlow, FlowCounters

            self.flow = BedFlow(case, self.stepper.dem, particles)
            if gas is None:
                self.flow.check_start(particles)
            else:
                self.flow.counters = FlowCounters(**self.meta["flow"])
        if gas is None:
            if stages_differ(case):  # the settled bed's near-triangle list names the settle's triangles
                self.stepper.dem.drop_mesh_contacts(particles)
            gas = self.stepper.initial_gas(particles)
            self.write_frame(particles, gas)
            self.checkpoint(particles, gas)
        wall0 = time.perf_counter() - self.meta["wall_s"]
        next_ckpt = gas.time + case.time.checkpoint_interval
        steps_dem = 0
        with SimProgress("blast", case.time.end, quiet=quiet, t_start=gas.time) as bar:
            while self.meta["frame"] < len(self.frames):
                t_frame = self.frames[self.meta["frame"]]
                n = self.stepper.interval(gas)
                # land exactly on the frame time (to within one DEM step) in equal steps
                n = frame_step(n, int(round((t_frame - gas.time) / self.stepper.dem.dt)))
                gas = self.stepper.advance(particles, gas, n)
                steps_dem += n
                self.meta["coupling_steps"] += 1
                if self.flow is not None and self.flow.due(self.meta["coupling_steps"]):
                    particles = self.flow.apply(particles, gas.time)
                self.meta["wall_s"] = time.perf_counter() - wall0
                bar.update(gas.time, n)
                if gas.time >= t_frame - 0.5 * self.stepper.dem.dt:
                    self.write_frame(particles, gas)
                stop = flag is not None and flag.is_set()
                if gas.time >= next_ckpt or stop:
                    self.checkpoint(particles, gas)
                    next_ckpt = gas.time + case.time.checkpoint_interval
                if stop:
                    raise KeyboardInterrupt
        self.checkpoint(particles, gas)
        return self.summary(particles, gas)

    def summary(self, particles, gas) -> dict:
        ex = self.stepper.exchange
        dp = self.meta["pressure_drop"]
        flow = {} if self.flow is None else {
            "flow": {**self.flow.balance(particles), "frames": self.meta.get("flow_frames", [])}}
        return {
            "particles": int(particles.n_bodies),
            "blast_velocity_m_s": self.case.blast.velocity,
            "simulated_s": float(gas.time),
            "blast_wall_time_s": float(self.meta["wall_s"]),
            "coupling_steps": int(self.meta["coupling_steps"]),
            "frames": int(self.meta["frame"]),
            "cells": int(np.prod(self.case.gas.cells)),
            "bed_pressure_drop_pa": dp,
            "bed_pressure_drop_final_pa": dp[-1][1] if dp else None,
            "momentum_to_gas_Ns": ex.to_gas.tolist(),
            "momentum_to_particles_Ns": ex.to_particles.tolist(),
            **flow,
        }

