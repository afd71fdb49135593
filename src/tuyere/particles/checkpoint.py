"""Exact save and restore of a `ParticleState` (HDF5).

Everything that the next step depends on is stored bit for bit: positions,
velocities, forces and torques of the current step, the contact history
(pair springs in the neighbour list, wall springs), the neighbour list with
its reference positions, chunking and capacity, time and step. A restored
state continued is the run that was not stopped, bit for bit (with the same
`DEMSystem`).

A state of clumps carries its bodies too (the group ``bodies``: `RigidBodies`'
arrays but ``row``, which the sub-spheres' ids give back) and the ``body`` of
each row.

Each file carries a SHA-256 of its arrays and counters (attribute ``sha256``),
and `load_state` checks it and every array's dtype, shape, values and counts
against the others, so that a damaged file is refused with one line instead
of crashing a compiled kernel.
"""

from __future__ import annotations

import hashlib
from dataclasses import fields
from pathlib import Path

import h5py
import numpy as np

from tuyere.errors import CaseError
from tuyere.io.rundir import h5_atomic
from tuyere.particles.state import MeshContacts, ParticleState, RigidBodies

FORMAT = "tuyere.particles.state/3"
#: older formats still read: the arrays they hold that the state no longer has (in the checksum, then dropped)
_OLDER = {"tuyere.particles.state/1": ("fluid_impulse",), "tuyere.particles.state/2": ()}
_SCALARS = ("time", "step", "builds", "list_built")
#: the fields of a state that are not plain arrays of every state
_OPTIONAL = ("body", "bodies", "mesh_contacts")
#: the near-triangle list of a state stepped with mesh walls (``feature`` is scratch, not kept)
_MESH_FIELDS = ("offsets", "entries", "shear", "built")
#: the bodies' arrays a file holds (``row`` is rebuilt from the sub-spheres' ids)
_BODY_FIELDS = ("position", "velocity", "orientation", "angular_momentum", "angular_velocity", "mass", "inertia",
                "volume", "force", "torque", "start", "offset", "share")
_BODY_UNITS = {"position": "m", "velocity": "m/s", "angular_momentum": "kg m^2/s", "angular_velocity": "rad/s",
               "mass": "kg", "inertia": "kg m^2", "volume": "m^3", "force": "N", "torque": "N m", "offset": "m",
               "share": "m^3"}
_LIST = ("neighbours", "shear")
_UNITS = {"position": "m", "velocity": "m/s", "angular_velocity": "rad/s", "radius": "m", "mass": "kg",
          "inertia": "kg m^2", "force": "N", "torque": "N m", "wall_shear": "m",
          "shear": "m", "reference_position": "m"}


_FLOATS = ("position", "velocity", "angular_velocity", "radius", "mass", "inertia", "force", "torque",
           "wall_shear", "shear", "reference_position")
_INTS = {"ids": np.int64, "offsets": np.int64, "neighbours": np.int32, "wall_flags": np.int64, "chunk": np.int64,
         "span": np.int64}


def _digest(arrays: dict, scalars: dict) -> str:
    """SHA-256 of named arrays (name, dtype, shape and bytes) and scalars."""
    h = hashlib.sha256(repr(sorted(scalars.items())).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name} {a.dtype.str} {a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_state(path: str | Path, state: ParticleState) -> None:
    """Write ``state`` to ``path`` (HDF5, atomically: a temporary file renamed
    into place)."""
    m = state.n_pairs
    arrays = {fl.name: getattr(state, fl.name) for fl in fields(state) if fl.name not in _SCALARS + _OPTIONAL}
    for name in _LIST:
        arrays[name] = arrays[name][:m]
    if state.bodies is not None:
        arrays["body"] = state.body
        arrays.update({f"bodies/{name}": getattr(state.bodies, name) for name in _BODY_FIELDS})
    if state.mesh_contacts is not None:
        mc, k = state.mesh_contacts, int(state.mesh_contacts.offsets[-1])
        arrays.update({"mesh/offsets": mc.offsets, "mesh/entries": mc.entries[:k], "mesh/shear": mc.shear[:k],
                       "mesh/built": mc.built})
    scalars = dict(time=float(state.time), step=int(state.step), builds=int(state.builds),
                   list_built=bool(state.list_built), capacity=int(state.neighbours.shape[0]))
    with h5_atomic(path) as f:
        f.attrs["format"] = FORMAT
        for k, v in scalars.items():
            f.attrs[k] = v
        f.attrs["sha256"] = _digest(arrays, scalars)
        for name, arr in arrays.items():
            ds = f.create_dataset(name, data=arr)
            unit = _BODY_UNITS.get(name.removeprefix("bodies/")) if name.startswith("bodies/") else _UNITS.get(name)
            if unit:
                ds.attrs["units"] = unit


def load_state(path: str | Path) -> ParticleState:
    """Read a state written by `save_state`.

    Raises
    ------
    CaseError
        Not a readable state file, a checksum that does not match (a damaged
        file), or arrays that disagree in dtype, shape or count, or hold
        values no state has (NaN, a neighbour index outside the particles).
    """
    try:
        with h5py.File(path, "r") as f:
            fmt = f.attrs.get("format")
            if fmt != FORMAT and fmt not in _OLDER:
                raise KeyError(f"format {fmt!r}, {FORMAT!r} expected")
            kw = {fl.name: f[fl.name][...] for fl in fields(ParticleState) if fl.name not in _SCALARS + _OPTIONAL}
            dropped = {name: f[name][...] for name in _OLDER.get(fmt, ())}
            clumps = {}
            if "bodies" in f:
                clumps = {"body": f["body"][...], **{f"bodies/{name}": f[f"bodies/{name}"][...] for name in _BODY_FIELDS}}
            mesh = {f"mesh/{name}": f[f"mesh/{name}"][...] for name in _MESH_FIELDS} if "mesh" in f else {}
            cap = int(f.attrs["capacity"])
            scal = dict(time=float(f.attrs["time"]), step=int(f.attrs["step"]), builds=int(f.attrs["builds"]),
                        list_built=bool(f.attrs["list_built"]))
            stored = f.attrs.get("sha256")  # absent in files written before it was added
    except (OSError, KeyError, ValueError, TypeError) as err:
        raise CaseError(f"{path}: not a readable particle state ({err})") from None
    if stored is not None and _digest({**kw, **dropped, **clumps, **mesh}, {**scal, "capacity": cap}) != stored:
        raise CaseError(f"{path}: damaged (its arrays do not match the checksum written with them)")
    _check_arrays(path, kw, cap)
    for name in _LIST:
        full = np.zeros((cap,) + kw[name].shape[1:], kw[name].dtype)
        full[: len(kw[name])] = kw[name]
        kw[name] = full
    if clumps:
        kw["body"] = clumps.pop("body")
        kw["bodies"] = _bodies(path, {k.removeprefix("bodies/"): v for k, v in clumps.items()}, kw)
    if mesh:
        kw["mesh_contacts"] = _mesh_contacts(path, {k.removeprefix("mesh/"): v for k, v in mesh.items()}, kw)
    return ParticleState(**kw, **scal)


def _mesh_contacts(path, arrays: dict, kw: dict) -> MeshContacts:
    """The near-triangle list of a file, checked for its shapes and counts (`CaseError` naming the array)."""
    n, off, ent, shear = kw["radius"].shape[0], arrays["offsets"], arrays["entries"], arrays["shear"]
    k = len(ent)
    if (off.dtype != np.int64 or off.shape != (n + 1,) or off[0] != 0 or np.any(np.diff(off) < 0) or off[-1] != k
            or ent.dtype != np.int64 or np.any(ent < 0) or shear.shape != (k, 3) or arrays["built"].shape != (1,)):
        raise CaseError(f"{path}: mesh: not a near-triangle list of {n} particles; not a readable particle state")
    out = MeshContacts.create(n, 4 * n + 16 if 4 * n + 16 > k else k)
    out.offsets[:], out.entries[:k], out.shear[:k], out.built[:] = off, ent, shear, arrays["built"]
    return out


def _bodies(path, arrays: dict, kw: dict) -> RigidBodies:
    """The `RigidBodies` of a file, checked against the sub-spheres (`CaseError` naming the array)."""
    def bad(name, what):
        raise CaseError(f"{path}: bodies/{name}: {what}; not a readable particle state")

    n = kw["ids"].shape[0]
    start = arrays["start"]
    if start.dtype != np.int64 or start.ndim != 1 or start.shape[0] < 2:
        bad("start", "(B + 1,) int64 expected")
    nb = start.shape[0] - 1
    if start[0] != 0 or start[-1] != n or np.any(np.diff(start) < 1):
        bad("start", f"not the sub-sphere ranges of {nb} bodies of {n} spheres")
    shapes = {"position": (nb, 3), "velocity": (nb, 3), "orientation": (nb, 4), "angular_momentum": (nb, 3),
              "angular_velocity": (nb, 3), "mass": (nb,), "inertia": (nb, 3), "volume": (nb,), "force": (nb, 3),
              "torque": (nb, 3), "offset": (n, 3), "share": (n,)}
    for name, shape in shapes.items():
        a = arrays[name]
        if a.dtype != np.float64 or a.shape != shape:
            bad(name, f"{a.dtype} {a.shape}, float64 {shape} expected")
        if not np.all(np.isfinite(a)):
            bad(name, "values that are not finite")
    for name in ("mass", "inertia", "volume", "share"):
        if not np.all(arrays[name] > 0):
            bad(name, "values <= 0")
    body = kw["body"]
    if body.dtype != np.int64 or body.shape != (n,) or not np.array_equal(
            body, np.repeat(np.arange(nb), np.diff(start))[kw["ids"]]):
        raise CaseError(f"{path}: body: not the bodies of the sub-spheres' ids; not a readable particle state")
    row = np.empty(n, np.int64)
    row[kw["ids"]] = np.arange(n)
    return RigidBodies(**arrays, row=row)


def _check_arrays(path, kw: dict, capacity: int) -> None:
    """Dtypes, shapes, finite values and counts that agree, or `CaseError` naming the array."""
    def bad(name, what):
        raise CaseError(f"{path}: {name}: {what}; not a readable particle state")

    for name in _FLOATS:
        if kw[name].dtype != np.float64:
            bad(name, f"dtype {kw[name].dtype}, float64 expected")
        if not np.all(np.isfinite(kw[name])):
            bad(name, "values that are not finite")
    for name, dtype in _INTS.items():
        if kw[name].dtype != dtype:
            bad(name, f"dtype {kw[name].dtype}, {np.dtype(dtype)} expected")
    n = kw["radius"].shape[0] if kw["radius"].ndim == 1 else -1
    if n < 1:
        bad("radius", f"shape {kw['radius'].shape}, (N,) with N >= 1 expected")
    w = kw["wall_shear"].shape[1] if kw["wall_shear"].ndim == 3 else 0
    c = kw["span"].shape[0] if kw["span"].ndim == 1 else 0
    m = len(kw["neighbours"])
    shapes = {"position": (n, 3), "velocity": (n, 3), "angular_velocity": (n, 3), "mass": (n,), "inertia": (n,),
              "force": (n, 3), "torque": (n, 3), "ids": (n,), "wall_shear": (n, w, 3),
              "offsets": (n + 1,), "neighbours": (m,), "shear": (m, 3), "reference_position": (n, 3),
              "wall_flags": (n,), "chunk": (c + 1,), "span": (c,)}
    for name, shape in shapes.items():
        if kw[name].shape != shape:
            bad(name, f"shape {kw[name].shape}, {shape} expected for {n} particles")
    if c < 1:
        bad("span", "no force chunk")
    for name in ("radius", "mass", "inertia"):
        if not np.all(kw[name] > 0):
            bad(name, "values <= 0")
    if not np.array_equal(np.sort(kw["ids"]), np.arange(n)):
        bad("ids", f"not a permutation of 0..{n - 1}")
    off = kw["offsets"]
    if off[0] != 0 or np.any(np.diff(off) < 0) or off[-1] != m or m > capacity:
        bad("offsets", f"not row starts of the {m} listed pairs (capacity {capacity})")
    rows = np.repeat(np.arange(n), np.diff(off))
    if np.any(kw["neighbours"] <= rows) or np.any(kw["neighbours"] >= n):
        bad("neighbours", f"indices outside row < j < {n}")
    ch, span = kw["chunk"], kw["span"]
    if ch[0] != 0 or np.any(np.diff(ch) < 0) or ch[-1] not in (0, n) or np.any(span < 0) or np.any(span > n):
        bad("chunk", f"not force-chunk row ranges of {n} particles")
    if np.any(kw["wall_flags"] < 0) or np.any(kw["wall_flags"] >= 1 << max(w, 0)):
        bad("wall_flags", f"bits beyond the {w} walls")
