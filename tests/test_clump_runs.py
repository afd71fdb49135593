"""A bed of clumps through the whole run: pack, settle, blast, checkpoint and resume, snapshots, VTK, the void."""

import json

import h5py
import numpy as np
import pytest

from tuyere.case import load_case
from tuyere.cli import main
from tuyere.io.snapshots import list_snapshots, read_particle_snapshot
from tuyere.particles import DEMSystem, pack

CLUMPS = ["particles.shape='trimer'", "particles.count=150", "settle.max_time=1.0", "time.end=0.04",
          "time.checkpoint_interval=0.02", "morphology.window=[0, 0.04]"]


class _Killed(BaseException):
    """Stands for SIGKILL: nothing runs after it."""


def test_a_packed_charge_of_clumps_has_no_overlap_and_random_orientations():
    """The charge of clumps: no two sub-spheres of different clumps overlap, none touches a wall, each clump
    at its volume-equivalent diameter within the case's spread; the orientations are uniform on the
    rotation group (Shoemake's normalised 4D Gaussian), so each body axis points uniformly over the sphere:
    the z component of each is uniform on [-1, 1] (Archimedes), by a Kolmogorov-Smirnov test at p > 1e-3
    each (a false alarm once in a thousand seeds; uniform Euler angles, whose cos(beta) is not uniform, give
    p of 2e-9 to 3e-4 at this count)."""
    from scipy.spatial.transform import Rotation
    from scipy.stats import kstest

    case = load_case("tiny", ["particles.shape='tetrahedron'", "particles.count=500", "particles.diameter_min=0.018",
                              "particles.diameter_max=0.022"])
    state = pack(case)
    b = state.bodies
    assert state.count == 4 * 500 and b.count == 500
    d = np.cbrt(6 / np.pi * b.volume)
    p = case.particles
    assert np.all(d >= p.diameter_min * (1 - 1e-6)) and np.all(d <= p.diameter_max * (1 + 1e-6))
    system = DEMSystem.from_case(case, case.dem.step)
    system.prepare(state)
    assert system.elastic_energy(state) == 0.0  # no contact at all, pairs or walls
    axes = Rotation.from_quat(b.orientation[:, [1, 2, 3, 0]]).as_matrix()  # columns: the body axes in space
    for k in range(3):
        assert kstest(axes[:, 2, k], "uniform", args=(-1, 2)).pvalue > 1e-3


def test_a_clump_blast_resumes_bit_for_bit_and_carries_its_bodies(tmp_path, monkeypatch):
    """A tiny bed of trimers blasted for 0.04 s, and the same blast killed after its first checkpoint and
    resumed: the same snapshots to the bit; each snapshot holds the bodies and each sub-sphere's body; the
    gas and the bodies exchange equal and opposite momentum; VTK carries the body id; the void is measured."""
    from tuyere import blast, runner

    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    case = load_case("tiny", CLUMPS)
    runner.blast_case(case, tmp_path / "whole", quiet=True)
    checkpoint = blast.BlastRun.checkpoint

    def kill_after_the_second(self, particles, gas):
        checkpoint(self, particles, gas)
        if self.meta["generation"] == 2:
            raise _Killed

    with monkeypatch.context() as mp:
        mp.setattr(blast.BlastRun, "checkpoint", kill_after_the_second)
        with pytest.raises(_Killed):
            runner.blast_case(case, tmp_path / "killed", quiet=True)
    (tmp_path / "killed" / "lock").unlink(missing_ok=True)
    main(["run", "--resume", str(tmp_path / "killed"), "--quiet"])
    got, want = list_snapshots(tmp_path / "killed"), list_snapshots(tmp_path / "whole")
    assert [p.name for p in got] == [p.name for p in want] and len(want) >= 3
    for a, b in zip(got, want):
        with h5py.File(a) as fa, h5py.File(b) as fb:
            for name in ("position", "velocity", "body", "bodies/position", "bodies/orientation"):
                assert np.array_equal(fa[name][...], fb[name][...]), (a.name, name)
    snap = read_particle_snapshot(want[-1])
    assert snap["bodies"]["position"].shape == (150, 3) and snap["bodies"]["orientation"].shape == (150, 4)
    assert np.array_equal(np.bincount(snap["body"]), np.full(150, 3))
    s = json.loads((tmp_path / "whole" / "summary.json").read_text())
    assert s["particles"] == 150 and s["stage"] == "done"
    assert s["momentum_to_gas_Ns"] == pytest.approx([-m for m in s["momentum_to_particles_Ns"]], rel=1e-9)
    assert (tmp_path / "whole" / "morphology" / "morphology.json").is_file()
    main(["export", "vtk", str(tmp_path / "whole")])
    vtp = sorted((tmp_path / "whole" / "vtk").glob("particles_*.vtp"))[-1].read_text()
    assert 'Name="body"' in vtp


def test_a_bed_of_clumps_given_with_bed_is_checked_by_its_clumps_sizes(tmp_path):
    """`tuyere run --bed` on a bed of clumps: their volume-equivalent radii, not their (smaller) sub-spheres',
    are held to the case's diameter range; the same bed under another diameter range is refused by name."""
    from tuyere.errors import CaseError
    from tuyere.particles.checkpoint import save_state
    from tuyere.runner import load_bed

    case = load_case("tiny", CLUMPS)
    save_state(tmp_path / "bed.h5", pack(case))
    assert load_bed(case, tmp_path / "bed.h5").bodies.count == 150
    smaller = load_case("tiny", CLUMPS + ["particles.diameter=0.01"])
    with pytest.raises(CaseError, match=r"bed\.h5: a bed of 150 clumps of radius"):
        load_bed(smaller, tmp_path / "bed.h5")
