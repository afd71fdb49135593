"""``tuyere export vtk``: a run directory as ParaView files.

Each particle snapshot becomes ``vtk/particles_NNNNNN.vtp`` (points with
radius and velocity, and the clump's id of each sub-sphere), each gas snapshot ``vtk/gas_NNNNNN.vtr`` (rectilinear
grid, cell data eps, u, p, k, epsilon_turb, nu_t), and ``vtk/particles.pvd``
and ``vtk/gas.pvd`` index them by time, so that ParaView opens each series as
one animated dataset.
"""

from __future__ import annotations

from pathlib import Path

import h5py

from tuyere.errors import CaseError
from tuyere.io.rundir import RunDir, write_text_atomic
from tuyere.io.snapshots import list_snapshots, read_particle_snapshot
from tuyere.io.vtk import write_particles_vtp, write_vtr

GAS_FIELDS = ("eps", "u", "p", "k", "epsilon_turb", "nu_t")
#: the export's folder inside a run folder
VTK_DIR = "vtk"


def _pvd(entries) -> str:
    rows = "".join(f'    <DataSet timestep="{t:.6g}" part="0" file="{name}"/>\n' for t, name in entries)
    return ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
            f"  <Collection>\n{rows}  </Collection>\n</VTKFile>\n")


def export_vtk(run_dir: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Write the ParaView files of a run; returns the two .pvd collections (those that have data)."""
    from tuyere.gas import GasGrid

    run_dir = Path(run_dir)
    case = RunDir(run_dir).case()
    out = Path(out_dir) if out_dir else run_dir / VTK_DIR
    out.mkdir(parents=True, exist_ok=True)
    particles, gas = list_snapshots(run_dir, "p"), list_snapshots(run_dir, "g")
    if not particles and not gas:
        raise CaseError(f"{run_dir}: no snapshots to export (snapshots/p_*.h5, gas/g_*.h5)")
    written = []
    entries = []
    for path in particles:
        snap = read_particle_snapshot(path)
        name = f"particles_{path.stem[2:]}.vtp"
        write_particles_vtp(out / name, snap["position"], snap["radius"], snap["velocity"], body=snap.get("body"))
        entries.append((snap["time"], name))
    if entries:
        write_text_atomic(out / "particles.pvd", _pvd(entries))
        written.append(out / "particles.pvd")
    grid = GasGrid.from_case(case)
    entries = []
    for path in gas:
        with h5py.File(path, "r") as f:
            fields = {k: f[k][...] for k in GAS_FIELDS if k in f}
            t = float(f.attrs["time"])
        name = f"gas_{path.stem[2:]}.vtr"
        write_vtr(out / name, grid, fields)
        entries.append((t, name))
    if entries:
        write_text_atomic(out / "gas.pvd", _pvd(entries))
        written.append(out / "gas.pvd")
    return written
