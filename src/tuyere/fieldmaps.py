"""The gas fields as pictures: ``RUN/fields/`` (``tuyere fields RUN``).

Maps of the x-y plane, seen along z as the movie and the morphology see the slot, of

- ``eps``: the void fraction ε (1);
- ``speed``: the gas speed |u|, interstitial (m/s);
- ``p``: the modified pressure p − ρ g·x, gauge (Pa; `tuyere.gas.io`);
- ``k`` and ``nu_t``: the turbulent kinetic energy (m²/s²) and eddy viscosity (m²/s), where
  ``gas.turbulence`` is ``k-epsilon``;
- ``slip``: |u − v_p| (m/s), v_p the volume-weighted mean velocity of the particles (sub-spheres) whose
  centres lie in the cell; blank where no centre does,

either at one stored time (the gas snapshot nearest to it) or as the mean over the gas snapshots in the
morphology window (the default; the last snapshot where none lies in it). Each cell column is averaged
over the slot's thickness (the cells along z; ``slip`` over the cells that hold particles), or taken on
the cell layer that holds a chosen z.

Each map is a PNG with its colour bar and units, the tuyere in grey and, where the run has a morphology,
the void's P > 50 % boundary (``morphology/probability.npz``'s ``void_50``) drawn over it, framed to the
case's morphology view. Its PNG text holds ``field``, ``units``, ``shape`` (nx x ny) and ``time``.
Beside them: ``fields.npz`` (each map's (nx, ny) array, ``x`` and ``y`` the cell centres, m) and
``fields.json`` (per map: name, label, units, shape, file, min, max; the time or window, the projection).
Files the run did not write are never overwritten (`tuyere.io.rundir.RunDir.owns`).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from tuyere.errors import CaseError
from tuyere.io.rundir import GAS_DIR, RunDir, atomic_path, write_json_atomic

#: name -> (label, units, colour map)
FIELDS = {
    "eps": ("void fraction ε", "1", "cividis"),
    "speed": ("gas speed |u| (interstitial)", "m/s", "viridis"),
    "p": ("modified pressure p − ρg·x (gauge)", "Pa", "plasma"),
    "k": ("turbulent kinetic energy k", "m²/s²", "magma"),
    "nu_t": ("eddy viscosity ν_t", "m²/s", "magma"),
    "slip": ("slip |u − v_p|", "m/s", "viridis"),
}
TURBULENT = ("k", "nu_t")
DPI = 150


def field_names(case) -> list[str]:
    """The maps a case has: all of `FIELDS`, less k and ν_t where the gas is laminar."""
    return [n for n in FIELDS if case.gas.turbulence == "k-epsilon" or n not in TURBULENT]


def particle_velocity_in_cells(snapshot: dict, shape, spacing, origin):
    """(nx, ny, nz, 3) volume-weighted mean particle velocity per cell, m/s, NaN in cells holding no
    particle centre; and the (nx, ny, nz) particle volume per cell, m³ (the sub-spheres of clumps each
    count with their own volume)."""
    pos, vel = np.asarray(snapshot["position"], float), np.asarray(snapshot["velocity"], float)
    vol = (4.0 / 3.0) * np.pi * np.asarray(snapshot["radius"], float) ** 3
    idx = np.floor((pos - origin) / spacing).astype(np.int64)
    for a in range(3):
        np.clip(idx[:, a], 0, shape[a] - 1, out=idx[:, a])
    flat = np.ravel_multi_index(idx.T, shape)
    n = int(np.prod(shape))
    weight = np.bincount(flat, vol, n)
    mean = np.stack([np.bincount(flat, vol * vel[:, a], n) for a in range(3)], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = mean / weight[:, None]
    mean[weight == 0] = np.nan
    return mean.reshape(*shape, 3), weight.reshape(shape)


def plane_maps(gas: dict, names, *, spacing, origin, snapshot: dict | None = None, z: float | None = None) -> dict:
    """The (nx, ny) map of each field of ``names`` from one gas snapshot's cell-centred arrays ``gas``
    (``eps``, ``u``, ``p``, ``k``, ``nu_t``): the mean over z, or the cell layer that holds ``z`` (m).
    ``slip`` needs the particle ``snapshot`` of the same time."""
    nz = gas["eps"].shape[2]
    layer = None if z is None else int(np.clip(np.floor((z - origin[2]) / spacing[2]), 0, nz - 1))

    def project(a):
        if layer is not None:
            return a[:, :, layer]
        with warnings.catch_warnings():  # an all-NaN column (no particle) stays NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmean(a, axis=2)

    out = {}
    for n in names:
        if n == "speed":
            out[n] = project(np.linalg.norm(gas["u"], axis=-1))
        elif n == "slip":
            vp, _ = particle_velocity_in_cells(snapshot, gas["eps"].shape, spacing, origin)
            out[n] = project(np.linalg.norm(gas["u"] - vp, axis=-1))
        else:
            out[n] = project(gas[n])
    return out


def _gas_names(names) -> tuple[str, ...]:
    need = {"eps"} | {n for n in names if n in ("p", "k", "nu_t")}
    if {"speed", "slip"} & set(names):
        need.add("u")
    return tuple(sorted(need))


def _pairs(run_dir):
    """(gas snapshot, particle snapshot) pairs of a run, in time order, with their times."""
    from tuyere.io.snapshots import gas_snapshot_of, list_snapshots, snapshot_times

    pairs = [(g, p) for p in list_snapshots(run_dir) if (g := gas_snapshot_of(p)).is_file()]
    if not pairs:
        raise CaseError(f"{RunDir(run_dir).path / GAS_DIR}: no gas snapshots (g_NNNNNN.h5) beside the particle "
                        "snapshots; nothing to map")
    return pairs, snapshot_times([g for g, _ in pairs])


def run_maps(run_dir, case=None, *, time: float | None = None, z: float | None = None) -> dict:
    """The maps of a run: ``{"maps": {name: (nx, ny) array}, "x", "y" (cell centres, m), "time_s"`` (the
    snapshot's, or None) ``, "window_s"`` (the averaged window, or None) ``, "snapshots"`` (how many
    were averaged) ``, "z_m"}``. ``time``: the snapshot nearest to it; default the mean over the
    morphology window."""
    from tuyere.gas.io import read_gas_fields
    from tuyere.io.snapshots import read_particle_snapshot

    run = RunDir(run_dir)
    case = case if case is not None else run.case()
    names = field_names(case)
    pairs, times = _pairs(run_dir)
    t = np.asarray(times)
    if time is not None:
        chosen, window = [int(np.argmin(np.abs(t - time)))], None
    else:
        t0, t1 = case.morphology.window
        eps = 1e-9 * max(1.0, abs(t1))
        chosen = [i for i in range(len(t)) if t0 - eps <= t[i] <= t1 + eps] or [len(t) - 1]
        window = [float(t[chosen[0]]), float(t[chosen[-1]])] if len(chosen) > 1 else None
    total = None
    for i in chosen:
        g, p = pairs[i]
        _, gas, spacing, origin = read_gas_fields(g, _gas_names(names))
        snap = read_particle_snapshot(p) if "slip" in names else None
        maps = plane_maps(gas, names, spacing=spacing, origin=origin, snapshot=snap, z=z)
        if total is None:
            total = {n: np.zeros_like(m) for n, m in maps.items()}
            counts = {n: np.zeros(m.shape) for n, m in maps.items()}
        for n, m in maps.items():
            ok = np.isfinite(m)
            total[n][ok] += m[ok]
            counts[n] += ok
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = {n: np.where(counts[n] > 0, total[n] / np.maximum(counts[n], 1), np.nan) for n in total}
    nx, ny = mean["eps"].shape
    return {"maps": mean, "x": origin[0] + (np.arange(nx) + 0.5) * spacing[0],
            "y": origin[1] + (np.arange(ny) + 0.5) * spacing[1], "spacing": spacing, "origin": origin,
            "time_s": float(t[chosen[0]]) if window is None else None, "window_s": window,
            "snapshots": len(chosen), "z_m": z}


def void_boundary(run_dir) -> np.ndarray | None:
    """The run's void at P > 50 % (bool (H, W), row 0 at the top, over the morphology view), or None
    without a morphology (or one written before the voids were stored)."""
    path = RunDir(run_dir).morphology_dir / "probability.npz"
    if not path.is_file():
        return None
    with np.load(path) as z:
        return z["void_50"] if "void_50" in z.files else None


def draw_void(ax, void, view, **kw):
    """The P > 50 % void's boundary (``void`` over ``view``, `void_boundary`) as a line in metres."""
    if void is None or not void.any():
        return
    style = dict(colors="white", linewidths=1.4) | kw
    ax.contour(void.astype(float), levels=[0.5], extent=(view.x0, view.x1, view.y0, view.y1), origin="upper",
               **style)


def draw_tuyere(ax, case):
    """The tuyere's protruding pipe as a grey rectangle (m)."""
    from matplotlib.patches import Rectangle

    t = case.tuyere
    ax.add_patch(Rectangle((0.0, t.axis_height - t.outer / 2), max(t.protrusion, 0.002), t.outer, color="0.55",
                           zorder=3))


def map_figure(path, name: str, data, extent, case, view, *, when: str, void=None) -> Path:
    """One map as PNG at ``path`` (atomically): the (nx, ny) ``data`` of the cells spanning ``extent``
    (x0, x1, y0, y1, m), with its colour bar and units, the tuyere and the void's boundary; PNG text: field,
    units, shape, time."""
    label, units, cmap = FIELDS[name]
    aspect = (view.y1 - view.y0) / (view.x1 - view.x0)
    fig, ax = plt.subplots(figsize=(6.0, min(max(4.6 * aspect, 2.5), 9.0) + 0.9), dpi=DPI)
    finite = data[np.isfinite(data)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if name == "eps":
        lo, hi = min(lo, 0.3), 1.0
    im = ax.imshow(np.ma.masked_invalid(data.T), origin="lower", extent=extent, cmap=cmap, vmin=lo,
                   vmax=hi if hi > lo else lo + 1e-12, interpolation="nearest")
    draw_tuyere(ax, case)
    draw_void(ax, void, view)
    ax.set_xlim(view.x0, view.x1)
    ax.set_ylim(view.y0, view.y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{case.name}: {label}\n{when}", fontsize=8, loc="left")
    fig.colorbar(im, ax=ax, label=f"{name} ({units})", fraction=0.046, pad=0.03)
    fig.tight_layout()
    meta = {"Title": f"{case.name}: {label}", "field": name, "units": units,
            "shape": f"{data.shape[0]}x{data.shape[1]}", "time": when, "Software": "tuyere"}
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", metadata=meta)
    plt.close(fig)
    return Path(path)


def write_fields(run_dir, case=None, *, time: float | None = None, z: float | None = None) -> list[Path]:
    """The maps of `run_maps` as ``RUN/fields/<name>.png``, ``fields.npz`` and ``fields.json``; returns
    their paths. `CaseError` (before anything is written) where one of them is a file the run did not
    write."""
    from tuyere.io import rundir
    from tuyere.morphology.render import View

    run = RunDir(run_dir)
    case = case if case is not None else run.case()
    out = run.fields_dir
    names = field_names(case)
    targets = [out / f"{n}.png" for n in names] + [out / "fields.npz", out / "fields.json"]
    for p in targets:
        if not run.owns(p):
            raise CaseError(f"{p}: a file this run did not write (summary.json's outputs do not name it); "
                            "move it away first")
    res = run_maps(run_dir, case, time=time, z=z)
    view, void = View.from_case(case), void_boundary(run_dir)
    when = (f"mean of {res['snapshots']} snapshots over {res['window_s'][0]:.4g}-{res['window_s'][1]:.4g} s"
            if res["window_s"] else f"t = {res['time_s']:.3f} s")
    when += ", over the slot's thickness" if z is None else f", at z = {z:g} m"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise rundir.write_error(out, err) from None
    (x0, y0), (dx, dy) = res["origin"][:2], res["spacing"][:2]
    extent = (x0, x0 + len(res["x"]) * dx, y0, y0 + len(res["y"]) * dy)  # the cells' outer faces
    written, entries = [], []
    for n in names:
        m = res["maps"][n]
        written.append(map_figure(out / f"{n}.png", n, m, extent, case, view, when=when, void=void))
        finite = m[np.isfinite(m)]
        label, units, _ = FIELDS[n]
        entries.append({"name": n, "label": label, "units": units, "shape": list(m.shape), "file": f"{n}.png",
                        "min": float(finite.min()) if finite.size else None,
                        "max": float(finite.max()) if finite.size else None})
    with atomic_path(out / "fields.npz") as tmp:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, x=res["x"], y=res["y"], **res["maps"])
    written.append(out / "fields.npz")
    write_json_atomic(out / "fields.json", {
        "time_s": res["time_s"], "window_s": res["window_s"], "snapshots": res["snapshots"], "z_m": z,
        "projection": "mean over the cells along z" if z is None else "the cell layer holding z",
        "void_boundary": "P > 50 %" if void is not None else None, "maps": entries})
    written.append(out / "fields.json")
    run.record_outputs(written)
    return written
