"""Particle and gas snapshots in HDF5, with units in attributes.

A particle snapshot ``snapshots/p_NNNNNN.h5`` holds datasets ``position``
(N, 3) m, ``velocity`` (N, 3) m/s, ``radius`` (N,) m, and attributes ``time``
(s) and ``step``. A bed of clumps holds its sub-spheres there, with ``body``
(N,) the clump of each, and the clumps in the group ``bodies``: ``position``
(B, 3) m (centres of mass), ``velocity`` (B, 3) m/s, ``orientation`` (B, 4)
(unit quaternions w, x, y, z, body frame to space), ``angular_velocity``
(B, 3) rad/s and ``volume`` (B,) m^3. A gas snapshot ``gas/g_NNNNNN.h5`` holds one dataset per
field (cell-centred arrays of shape (nx, ny, nz), or (nx, ny, nz, 3) for
vectors) with a ``units`` attribute, and the grid spacing as attributes.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from tuyere.errors import CaseError
from tuyere.io.rundir import GAS_DIR, SNAPSHOT_DIR, h5_atomic

PARTICLE_UNITS = {"position": "m", "velocity": "m/s", "radius": "m", "bodies/position": "m",
                  "bodies/velocity": "m/s", "bodies/angular_velocity": "rad/s", "bodies/volume": "m^3"}
#: the clumps' arrays of a snapshot (``bodies/NAME``)
BODY_FIELDS = ("position", "velocity", "orientation", "angular_velocity", "volume")


def snapshot_path(run_dir: str | Path, index: int, kind: str = "p") -> Path:
    folder = SNAPSHOT_DIR if kind == "p" else GAS_DIR
    return Path(run_dir) / folder / f"{kind}_{index:06d}.h5"


def write_h5(path: str | Path, datasets: dict, units: dict, attrs: dict) -> None:
    """Write named arrays (with a ``units`` attribute each) atomically."""
    with h5_atomic(path) as f:
        for name, arr in datasets.items():
            ds = f.create_dataset(name, data=np.asarray(arr))
            if name in units:
                ds.attrs["units"] = units[name]
        for k, v in attrs.items():
            f.attrs[k] = v


def write_particle_snapshot(path, *, time: float, step: int, position, velocity, radius, body=None,
                            bodies=None) -> None:
    """One snapshot; with clumps, ``body`` (N,) and ``bodies`` (`tuyere.particles.state.RigidBodies`)."""
    data = {"position": position, "velocity": velocity, "radius": radius}
    if bodies is not None:
        data["body"] = body
        data.update({f"bodies/{k}": getattr(bodies, k) for k in BODY_FIELDS})
    write_h5(path, data, PARTICLE_UNITS, {"time": float(time), "step": int(step), "time_units": "s"})


def read_particle_snapshot(path: str | Path) -> dict:
    """``{"time", "step", "position", "velocity", "radius"}`` of one snapshot, and with clumps ``body``
    and ``bodies`` (a dict of `BODY_FIELDS`)."""
    try:
        with h5py.File(path, "r") as f:
            out = {k: f[k][...] for k in ("position", "velocity", "radius")}
            if "bodies" in f:
                out["body"] = f["body"][...]
                out["bodies"] = {k: f[f"bodies/{k}"][...] for k in BODY_FIELDS}
            out["time"] = float(f.attrs["time"])
            out["step"] = int(f.attrs["step"])
    except (OSError, KeyError) as err:
        raise CaseError(f"{path}: not a readable particle snapshot ({err})") from None
    return out


def gas_snapshot_of(particle_path: str | Path) -> Path:
    """The gas snapshot written with the particle snapshot ``particle_path`` (``p_NNNNNN`` -> ``g_NNNNNN``);
    it may be absent."""
    particle_path = Path(particle_path)
    return particle_path.parent.parent / GAS_DIR / f"g_{particle_path.stem[2:]}.h5"


def list_snapshots(run_dir: str | Path, kind: str = "p") -> list[Path]:
    """Snapshot files of a run, in time order."""
    folder = Path(run_dir) / (SNAPSHOT_DIR if kind == "p" else GAS_DIR)
    return sorted(folder.glob(f"{kind}_*.h5"))


def snapshot_times(paths) -> list[float]:
    times = []
    for p in paths:
        with h5py.File(p, "r") as f:
            times.append(float(f.attrs["time"]))
    return times
