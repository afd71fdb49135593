"""The blast: the coupled run from a settled bed, with frames and checkpoints.

Blast time t starts at 0 when the gas is switched on. Every
``time.frame_interval`` the particles (``snapshots/p_NNNNNN.h5``) and the gas
(``gas/g_NNNNNN.h5``) are written; every ``time.checkpoint_interval`` (and on
Ctrl-C) a checkpoint: ``checkpoint/particles_G.h5`` + ``checkpoint/gas_G.h5``
of generation G, then ``checkpoint/checkpoint.json`` naming G (written last,
atomically), so that a kill at any moment leaves a consistent pair.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from tuyere.coupling.stepper import CoupledStepper
from tuyere.gas import read_gas_snapshot, write_gas_snapshot
from tuyere.io import rundir
from tuyere.io.snapshots import snapshot_path, write_particle_snapshot
from tuyere.particles import load_state, save_state
from tuyere.progress import SimProgress

CHECKPOINT_DIR = "checkpoint"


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
        self.ckpt_dir = self.run_dir / CHECKPOINT_DIR
        self.frames = _frame_times(case)
        self.stepper = CoupledStepper(case, on_diverge=self._save_diverged_gas)
        self.meta = {"generation": 0, "frame": 0, "pressure_drop": [], "wall_s": 0.0, "coupling_steps": 0,
                     "exchange_to_gas": [0.0] * 3, "exchange_to_particles": [0.0] * 3}

    # ------------------------------------------------------------ checkpoints
    def _save_diverged_gas(self, gas_state) -> None:
        write_gas_snapshot(self.ckpt_dir / "gas_last_good.h5", self.stepper.grid, gas_state)

    def checkpoint(self, particles, gas) -> None:
        g = self.meta["generation"] + 1
        save_state(self.ckpt_dir / f"particles_{g}.h5", particles)
        write_gas_snapshot(self.ckpt_dir / f"gas_{g}.h5", self.stepper.grid, gas)
        self.meta["generation"] = g
        self.meta["exchange_to_gas"] = self.stepper.exchange.to_gas.tolist()
        self.meta["exchange_to_particles"] = self.stepper.exchange.to_particles.tolist()
        rundir.write_json_atomic(self.ckpt_dir / "checkpoint.json", {**self.meta, "time": gas.time})
        for old in (f"particles_{g - 1}.h5", f"gas_{g - 1}.h5"):
            (self.ckpt_dir / old).unlink(missing_ok=True)

    def restore(self):
        """Particles and gas of the last checkpoint (None, None if there is none)."""
        meta = rundir.read_json(self.ckpt_dir / "checkpoint.json")
        if not meta:
            return None, None
        g = meta["generation"]
        particles = load_state(self.ckpt_dir / f"particles_{g}.h5")
        gas = read_gas_snapshot(self.ckpt_dir / f"gas_{g}.h5")
        self.meta.update({k: v for k, v in meta.items() if k != "time"})
        self.stepper.exchange.to_gas[:] = meta["exchange_to_gas"]
        self.stepper.exchange.to_particles[:] = meta["exchange_to_particles"]
        return particles, gas

    # ------------------------------------------------------------ frames
    def write_frame(self, particles, gas) -> None:
        i = self.meta["frame"]
        write_particle_snapshot(snapshot_path(self.run_dir, i, "p"), time=gas.time, step=particles.step,
                                position=particles.position, velocity=particles.velocity, radius=particles.radius)
        write_gas_snapshot(snapshot_path(self.run_dir, i, "g"), self.stepper.grid, gas)
        self.meta["pressure_drop"].append([gas.time, float(self.stepper.gas.pressure_drop(gas))])
        self.meta["frame"] = i + 1

    # ------------------------------------------------------------ the loop
    def run(self, particles, gas=None, *, quiet: bool = False, flag=None) -> dict:
        """Blast from ``particles`` (and ``gas``, when resuming) to ``time.end``."""
        case = self.case
        if gas is None:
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
        return {
            "particles": int(len(particles.radius)),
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
        }

