#!/usr/bin/env python3
"""Where the gas rises through the cut-down slot, in tuyere and in DPMFoam (issue 15, item 3).

Both codes' grids have a 4.42 mm layer of cells against the front and back
walls (tuyere's 4 cells of 4.43 mm, DPMFoam's 4.42 / 8.86 / 4.42 mm). Over a
window of the blast, this prints per code the time-mean upward gas flow
through the horizontal plane of cells nearest ``--plane`` mm (the
superficial velocity e u_y times the cell's x-z area, summed) and how it
splits:

* ``wall_layers``: the share in the two wall layers (half the slot's
  thickness: 0.50 for a gas that ignores the walls);
* ``tip_half``: the share in the half of the slot's width on the tuyere's side.

    python validation/dpmfoam/gas_paths.py --tuyere runs/cut-B --dpmfoam runs/dpm-886 --window 0.15:0.3

DPMFoam's times are the blast's plus the ``blast_start`` file's time (the
settled bed's, 0.2 s). Reads DPMFoam's ASCII ``alpha.air`` and ``U.air``
and its ``system/blockMeshDict`` (blocks of uniform cells, ``make_mesh.py``).
"""
from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np


def _internal_field(path: Path) -> np.ndarray:
    """The ``internalField`` of an ASCII OpenFOAM field: (n,) scalars or (n, 3) vectors."""
    text = path.read_text()
    m = re.search(r"internalField\s+nonuniform\s+List<(scalar|vector)>\s*(\d+)\s*\(", text)
    if m is None:
        raise SystemExit(f"{path}: no nonuniform internalField")
    n, body = int(m.group(2)), text[m.end():]
    if m.group(1) == "scalar":
        return np.array(body.split(None, n)[:n], float)
    rows = re.findall(r"\(([^()]*)\)", body)[:n]
    return np.array([r.split() for r in rows], float)


def block_cells(block_mesh_dict: Path) -> tuple[np.ndarray, np.ndarray]:
    """Cell centres (n, 3) m and sizes (n, 3) m of a blockMeshDict of uniform hex blocks, in
    OpenFOAM's cell order (block by block, x fastest, then y, then z)."""
    text = block_mesh_dict.read_text()
    scale = float(re.search(r"(?:scale|convertToMeters)\s+([0-9.eE+-]+)\s*;", text).group(1))
    verts = re.search(r"vertices\s*\((.*?)\n\);", text, re.S).group(1)
    v = np.array(re.findall(r"\(\s*([-0-9.eE+]+)\s+([-0-9.eE+]+)\s+([-0-9.eE+]+)\s*\)", verts), float) * scale
    centres, sizes = [], []
    for hexv, counts in re.findall(r"hex\s*\(([\d\s]+)\)\s*\(([\d\s]+)\)", text):
        corner = v[[int(i) for i in hexv.split()]]
        lo, hi = corner.min(axis=0), corner.max(axis=0)
        n = np.array(counts.split(), int)
        h = (hi - lo) / n
        k, j, i = np.meshgrid(np.arange(n[2]), np.arange(n[1]), np.arange(n[0]), indexing="ij")
        c = lo + (np.stack([i, j, k], axis=-1).reshape(-1, 3) + 0.5) * h
        centres.append(c)
        sizes.append(np.broadcast_to(h, c.shape))
    return np.vstack(centres), np.vstack(sizes)


def _split(x, z, h_xz_area, flux, plane_rows, width, thickness, wall_layer):
    """Shares of the upward flow (flux > 0 summed) in the wall layers and in the tip half."""
    q = np.where(plane_rows, flux * h_xz_area, 0.0)
    total = q.sum()
    wall = q[(z < wall_layer) | (z > thickness - wall_layer)].sum()
    tip = q[x < 0.5 * width].sum()
    return total, wall / total, tip / total


def tuyere_paths(run: Path, t0: float, t1: float, plane: float, d) -> dict:
    """The split in the tuyere run at ``run``; ``d`` its case's `domain`."""
    from tuyere.gas.io import gas_fields_between

    out = []
    for _, f, h in gas_fields_between(run, t0, t1):
        nx, ny, nz = f["eps"].shape
        x, y, z = np.meshgrid(*[(np.arange(n) + 0.5) * s for n, s in zip((nx, ny, nz), h)], indexing="ij")
        row = np.abs(y - plane) == np.abs(y - plane).min()
        out.append(_split(x, z, h[0] * h[2], f["eps"] * f["u"][..., 1], row, d.length, d.thickness, 4.43e-3))
    return _summary(out, "tuyere", run)


def dpmfoam_paths(run: Path, t0: float, t1: float, plane: float, width: float, thickness: float) -> dict:
    start = float((run / "blast_start").read_text().split()[0]) if (run / "blast_start").is_file() else 0.2
    c, s = block_cells(run / "system" / "blockMeshDict")
    x, y, z = c.T
    dist = np.abs(y - plane)
    row = dist <= dist.min() + 1e-9
    out = []
    for folder in sorted((p for p in run.iterdir() if re.fullmatch(r"\d+(\.\d+)?", p.name)), key=lambda p: float(p.name)):
        t = float(folder.name) - start
        if not (t0 - 1e-9 <= t <= t1 + 1e-9) or not (folder / "U.air").is_file():
            continue
        alpha, u = _internal_field(folder / "alpha.air"), _internal_field(folder / "U.air")
        out.append(_split(x, z, s[:, 0] * s[:, 2], alpha * u[:, 1], row, width, thickness, 4.43e-3))
    return _summary(out, "DPMFoam", run)


def _summary(rows, code, run) -> dict:
    if not rows:
        raise SystemExit(f"{run}: no gas fields in the window")
    a = np.array(rows)
    return {"code": code, "run": str(run), "frames": len(rows), "upward_flow_m3_s": round(float(a[:, 0].mean()), 7),
            "wall_layers": round(float(a[:, 1].mean()), 3), "tip_half": round(float(a[:, 2].mean()), 3)}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tuyere", type=Path, required=True)
    ap.add_argument("--dpmfoam", type=Path, required=True)
    ap.add_argument("--window", default="0.15:0.3", help="T0:T1, s of blast")
    ap.add_argument("--plane", type=float, default=100.0, help="height of the plane, mm")
    a = ap.parse_args(argv)
    t0, t1 = map(float, a.window.split(":"))
    from tuyere.case import load_case
    from tuyere.io.rundir import RunDir

    d = load_case(RunDir(a.tuyere).case_file, force=True).domain
    tu = tuyere_paths(a.tuyere, t0, t1, a.plane * 1e-3, d)
    dp = dpmfoam_paths(a.dpmfoam, t0, t1, a.plane * 1e-3, d.length, d.thickness)
    for r in (tu, dp):
        print(json.dumps({"plane_mm": a.plane, "window_s": [t0, t1], **r}))


if __name__ == "__main__":
    main()
