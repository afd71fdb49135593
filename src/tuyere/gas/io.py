"""Gas fields on disk: one HDF5 file per frame, units in attributes."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from tuyere.errors import CaseError
from tuyere.gas.state import GasState
from tuyere.io.snapshots import write_h5

UNITS = {
    "eps": "1", "u": "m/s", "p": "Pa", "k": "m^2/s^2", "epsilon_turb": "m^2/s^3", "nu_t": "m^2/s",
    "u_face_x": "m/s", "u_face_y": "m/s", "u_face_z": "m/s",
}


def write_gas_snapshot(path: str | Path, grid, state: GasState) -> None:
    """Write ε, u (cell-centred, interstitial), p (modified, gauge), k, ε_t, ν_t and the staggered faces.

    Attributes: ``time`` (s), ``step``, ``spacing`` (m), ``origin`` (m),
    ``shape``. The face arrays make the file an exact restart (`read_gas_snapshot`).
    """
    data = {"eps": state.eps, "u": state.cell_velocity(), "p": state.p, "k": state.k,
            "epsilon_turb": state.epsilon_turb, "nu_t": state.nu_t,
            "u_face_x": state.u[0], "u_face_y": state.u[1], "u_face_z": state.u[2]}
    attrs = {"time": float(state.time), "step": int(state.step), "time_units": "s",
             "spacing": np.array(grid.spacing), "origin": np.array(grid.origin), "shape": np.array(grid.shape),
             "pressure": "modified pressure p - rho g.x, gauge"}
    write_h5(path, data, UNITS, attrs)


def read_gas_snapshot(path: str | Path, grid=None) -> GasState:
    """The `GasState` stored by `write_gas_snapshot`; with ``grid``, checked to be a finite
    float64 state of that grid (`CaseError` naming the field otherwise)."""
    try:
        with h5py.File(path, "r") as f:
            u = tuple(f[f"u_face_{c}"][...] for c in "xyz")
            state = GasState(u, f["p"][...], f["k"][...], f["epsilon_turb"][...], f["nu_t"][...],
                             f["eps"][...], float(f.attrs["time"]), int(f.attrs["step"]))
    except (OSError, KeyError, ValueError, TypeError) as err:
        raise CaseError(f"{path}: not a readable gas snapshot ({err})") from None
    if grid is not None:
        fields = {f"u_face_{c}": (u[a], grid.face_shape(a)) for a, c in enumerate("xyz")}
        fields.update({k: (getattr(state, k), grid.shape) for k in ("p", "k", "epsilon_turb", "nu_t", "eps")})
        for name, (arr, shape) in fields.items():
            if arr.dtype != np.float64 or arr.shape != tuple(shape) or not np.all(np.isfinite(arr)):
                raise CaseError(f"{path}: {name}: {arr.dtype} of shape {arr.shape}, finite float64 of shape "
                                f"{tuple(shape)} expected for the case's grid; not a readable gas state")
    return state


def gas_fields_between(run_dir: str | Path, t0: float, t1: float, names=("u", "eps")):
    """Yield ``(time, {name: array}, spacing)`` of a run's gas snapshots with t0 <= time <= t1 (s),
    in time order; ``names`` are the snapshot's datasets (cell-centred ``u`` (nx, ny, nz, 3) m/s,
    ``eps``, ``p`` Pa, ...), ``spacing`` the cell sides (m)."""
    from tuyere.io.snapshots import list_snapshots

    for path in list_snapshots(run_dir, "g"):
        with h5py.File(path, "r") as f:
            t = float(f.attrs["time"])
            if t0 - 1e-9 <= t <= t1 + 1e-9:
                yield t, {k: f[k][...] for k in names}, np.array(f.attrs["spacing"], float)


def read_gas_fields(path: str | Path, names=("u",)) -> tuple[float, dict, np.ndarray, np.ndarray]:
    """``(time, {name: array}, spacing, origin)`` of one gas snapshot: its datasets ``names`` (cell-centred,
    `write_gas_snapshot`), the cell sides and the grid's corner (m); `CaseError` naming the file when it
    cannot be read."""
    try:
        with h5py.File(path, "r") as f:
            return (float(f.attrs["time"]), {k: f[k][...] for k in names}, np.array(f.attrs["spacing"], float),
                    np.array(f.attrs["origin"], float))
    except (OSError, KeyError) as err:
        raise CaseError(f"{path}: not a readable gas snapshot ({err})") from None
