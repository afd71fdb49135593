"""`tuyere.openfoam` and `tuyere bench cfd --peer`: the pimpleFoam peer's case and the bench's fields."""

import json
import re
import subprocess

import numpy as np
import pytest

from tuyere import openfoam
from tuyere.case import load_case
from tuyere.cli import main
from tuyere.cli.gas import ergun_coefficient
from tuyere.errors import CaseError

HAS_OPENFOAM = not openfoam.missing_programs()
needs_openfoam = pytest.mark.skipif(not HAS_OPENFOAM, reason="OpenFOAM (blockMesh, topoSet, pimpleFoam) not on PATH")
#: the peer fields of a bench's JSON
PEER_KEYS = {"peer", "peer_wall_s_per_simulated_s", "peer_wall_s", "peer_simulated_s", "peer_steps", "peer_dt_s",
             "peer_courant", "peer_pressure_drop_pa", "peer_floor_pressure_pa", "speed_ratio", "floor_pressure_pa"}
#: the fields of the bench without its peer (unchanged by the peer's option)
BENCH_KEYS = {"case", "cells", "grid", "steps", "dt_s", "courant", "wall_s", "wall_s_per_simulated_s",
              "simulated_s", "pressure_drop_pa", "inlet_kg_s", "outlet_kg_s"}


def test_darcy_forchheimer_coefficients_are_erguns():
    """d and f by hand for ε 0.4, 40 mm (paper-slot): d = 150 · 0.6²/(0.4³ · 0.04²) = 527 343.75 1/m²,
    f = 3.5 · 0.6/(0.4³ · 0.04) = 820.3125 1/m; and the sink μ d U + ρ f/2 U² they give is the pressure
    gradient tuyere's own frozen bed has in steady uniform flow (model A: ∇P = β u/ε, u = U/ε)."""
    d, f = openfoam.ergun_darcy_forchheimer(0.4, 0.04)
    assert d == pytest.approx(527343.75, rel=1e-12) and f == pytest.approx(820.3125, rel=1e-12)
    case = load_case("paper-slot")
    mu, rho, e = case.gas.viscosity, case.gas.density, 0.4
    for U in (0.01, 3.95, 232.0):  # Darcy-dominated, the bed's mean upflow, the blast
        u = np.array([[U / e, 0.0, 0.0]])
        beta = ergun_coefficient(case, np.array([e]), u)[0]
        assert mu * d * U + rho * f / 2 * U * U == pytest.approx(beta * (U / e) / e, rel=1e-12)
    for bad in ((0.0, 0.04), (1.0, 0.04), (0.4, 0.0)):
        with pytest.raises(ValueError):
            openfoam.ergun_darcy_forchheimer(*bad)


def _blocks(text):
    """(cells in x, y, z) of each hex of a blockMeshDict, and its vertices."""
    blocks = [tuple(map(int, m)) for m in re.findall(r"hex \([\d ]+\) \((\d+) (\d+) (\d+)\)", text)]
    verts = np.array(re.findall(r"^    \(([-\d.e]+) ([-\d.e]+) ([-\d.e]+)\)$", text, re.M), float)
    return blocks, verts


def _patch_faces(text, name):
    body = re.search(rf"    {name}\n    {{\n(.*?)\n    }}", text, re.S).group(1)
    return len(re.findall(r"^            \(", body, re.M)), re.search(r"type (\w+);", body).group(1)


def test_paper_slot_case_files(tmp_path):
    """paper-slot's 59 × 135 × 4 grid less the tuyere's 7 × 2 × 2 cells, in 17 blocks whose planes are
    whole cells; the tip one block face of 2 × 2 cells; z cyclic; the bed the 59 × 79 × 4 cells below
    3.5 m less the tuyere's; the coefficients, the blast and the inlet turbulence as the bench's."""
    case = load_case("paper-slot")
    info = openfoam.write_case(tmp_path, case, bed_height=3.5, end_time=0.05)
    text = (tmp_path / "system/blockMeshDict").read_text()
    blocks, verts = _blocks(text)
    assert len(blocks) == 17 and sum(a * b * c for a, b, c in blocks) == 59 * 135 * 4 - 7 * 2 * 2 == info["cells"]
    for axis, (n, length) in enumerate(((59, 2.6), (135, 6.0), (4, 0.1772))):
        cells = verts[:, axis] / (length / n)
        assert np.allclose(cells, np.round(cells), atol=1e-6) and verts[:, axis].max() == pytest.approx(length)
    assert _patch_faces(text, "inlet") == (1, "patch") and _patch_faces(text, "outlet")[1] == "patch"
    assert _patch_faces(text, "front")[1] == "cyclic" and _patch_faces(text, "walls")[1] == "wall"
    assert info["bed_cells"] == 59 * 79 * 4 - 7 * 2 * 2  # cell centres (j + 0.5) 6/135 < 3.5: j <= 78
    assert "box (-1 -1 -1) (3.6 3.5 1.1772)" in (tmp_path / "system/topoSetDict").read_text()
    fv = (tmp_path / "constant/fvOptions").read_text()
    assert "d               (527343.75 527343.75 527343.75);" in fv
    assert "f               (820.3125 820.3125 820.3125);" in fv and "type            DarcyForchheimer;" in fv
    assert "uniform (232 0 0)" in (tmp_path / "0/U").read_text()
    k_in = 1.5 * (0.05 * 232) ** 2
    eps_in = 0.09**0.75 * k_in**1.5 / (0.07 * 0.0886)
    assert f"internalField   uniform {k_in:.10g};" in (tmp_path / "0/k").read_text()
    assert f"internalField   uniform {eps_in:.10g};" in (tmp_path / "0/epsilon").read_text()
    assert "kEpsilon" in (tmp_path / "constant/turbulenceProperties").read_text()
    nu = (tmp_path / "constant/transportProperties").read_text()
    assert float(re.search(r"nu\s+([\d.e-]+);", nu).group(1)) == pytest.approx(1.88e-5 / 0.716, rel=1e-9)
    control = (tmp_path / "system/controlDict").read_text()
    assert "maxCo           1;" in control and "adjustTimeStep  yes;" in control and "endTime         0.05;" in control


def test_a_tuyere_spanning_the_thickness_and_a_flush_one(tmp_path):
    """tiny's tuyere spans its 2 z cells (no z planes inside: 2 × 3 × 1 blocks less the box); a flush
    tuyere (protrusion 0) leaves no box: the inlet is an opening in the left wall, 1 × 3 × 1 blocks."""
    case = load_case("tiny")
    info = openfoam.write_case(tmp_path / "a", case, bed_height=0.5, end_time=0.01)
    blocks, _ = _blocks((tmp_path / "a/system/blockMeshDict").read_text())
    assert len(blocks) == 5 and info["cells"] == 27 * 45 * 2 - 3 * 2 * 2 == sum(a * b * c for a, b, c in blocks)
    flush = load_case("tiny", ["tuyere.protrusion=0"])
    info = openfoam.write_case(tmp_path / "b", flush, bed_height=0.5, end_time=0.01)
    text = (tmp_path / "b/system/blockMeshDict").read_text()
    blocks, _ = _blocks(text)
    assert len(blocks) == 3 and info["cells"] == 27 * 45 * 2 and _patch_faces(text, "inlet") == (1, "patch")


def test_the_peer_refuses_what_it_cannot_reproduce(tmp_path):
    for override, key in (("blast.ramp_time=0.02", "blast"), ("gas.outlet_pressure=100", "gas.outlet_pressure")):
        with pytest.raises(CaseError, match=key):
            openfoam.write_case(tmp_path, load_case("tiny", [override]), bed_height=0.5, end_time=0.01)


TINY = ["bench", "cfd", "--case", "tiny", "--bed-height", "0.5", "--steps", "3", "--json"]


def test_bench_cfd_reports_the_peer_beside_its_rate(monkeypatch, capsys):
    """A mocked peer: its figures beside the bench's, over the bench's own window, and the ratio of rates."""
    calls = []

    def fake_peer_bench(case, *, bed_height, start, end, directory=None):
        calls.append((case.name, bed_height, start, end))
        return {"wall_s_per_simulated_s": 500.0, "wall_s": 1.0, "simulated_s": end - start, "steps": 9,
                "dt_s": 1e-4, "pressure_drop_pa": 1.0, "floor_pressure_pa": 2.0}

    monkeypatch.setattr(openfoam, "missing_programs", lambda: [])
    monkeypatch.setattr(openfoam, "peer_bench", fake_peer_bench)
    main([*TINY, "--peer"])
    rep = json.loads(capsys.readouterr().out)
    assert set(rep) == BENCH_KEYS | PEER_KEYS
    (name, height, start, end), = calls
    assert name == "tiny" and height == 0.5 and end - start == pytest.approx(rep["simulated_s"], rel=1e-12)
    assert rep["speed_ratio"] == pytest.approx(500.0 / rep["wall_s_per_simulated_s"], rel=1e-12)
    assert rep["peer_courant"] == 1.0 and rep["peer_floor_pressure_pa"] == 2.0


def test_bench_cfd_without_openfoam_warns_and_has_no_peer_fields(monkeypatch, capsys):
    monkeypatch.setattr(openfoam, "missing_programs", lambda: ["pimpleFoam"])
    main([*TINY, "--peer"])
    out, err = capsys.readouterr()
    assert set(json.loads(out)) == BENCH_KEYS
    assert err.count("\n") == 1 and "pimpleFoam not found" in err
    main(TINY)
    assert set(json.loads(capsys.readouterr().out)) == BENCH_KEYS


def test_the_script_without_openfoam_is_one_line(tmp_path):
    import sys
    from pathlib import Path

    script = Path(__file__).parents[1] / "validation/openfoam-gas/peer.py"
    proc = subprocess.run([sys.executable, str(script)], env={"PATH": str(tmp_path)}, capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "not found on PATH" in proc.stderr


@needs_openfoam
def test_openfoam_reads_the_case_as_written(tmp_path):
    """blockMesh and checkMesh on paper-slot's case: the cell count and the patches' face counts written,
    a mesh OpenFOAM passes; topoSet's bed zone the count write_case gives."""
    info = openfoam.write_case(tmp_path, load_case("paper-slot"), bed_height=3.5, end_time=0.01)
    env = openfoam._openfoam_env()
    for program in ("blockMesh", "checkMesh", "topoSet"):
        proc = subprocess.run([program], cwd=tmp_path, env=env, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stdout[-2000:]
        if program == "checkMesh":
            assert "Mesh OK." in proc.stdout
            assert int(re.search(r"cells:\s+(\d+)", proc.stdout).group(1)) == info["cells"]
            faces = dict(re.findall(r"^\s+(inlet|outlet)\s+(\d+)", proc.stdout, re.M))
            assert faces == {"inlet": "4", "outlet": str(59 * 4)}
    assert f"cellZoneSet bed now size {info['bed_cells']}" in proc.stdout


@needs_openfoam
def test_bench_cfd_peer_on_tiny(capsys):
    """A real peer on tiny (seconds): the same window to one pimpleFoam step, its step at Courant 1 at the
    inlet (U dt/h ≤ 1: the jet's cell is the fastest), and the far-side floor pressure (the bed's Ergun
    drop) of the two codes within 15 %. They differ by 6 % here, where the formulations part (ε-weighted
    inertia and turbulence in tuyere, superficial in pimpleFoam); the margin is what tells that from a
    wrong Ergun coefficient: a factor 2 on f (the model's halving of f) moves this inertia-dominated
    drop by ~2."""
    main([*TINY[:-3], "--steps", "20", "--json", "--peer"])
    r = json.loads(capsys.readouterr().out)
    assert set(r) == BENCH_KEYS | PEER_KEYS and r["speed_ratio"] > 0
    assert abs(r["peer_simulated_s"] - r["simulated_s"]) <= 1.01 * r["peer_dt_s"]
    assert 0.5 < r["peer_dt_s"] * 100.0 / (0.6 / 27) <= 1.0 + 1e-6
    mean = 0.5 * (r["floor_pressure_pa"] + r["peer_floor_pressure_pa"])
    assert abs(r["floor_pressure_pa"] - r["peer_floor_pressure_pa"]) < 0.15 * mean
