"""Run directories end to end: settle, Ctrl-C, resume, blast, morphology, VTK export."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from tuyere.case import load_case
from tuyere.cli import main
from tuyere.io.cache import settled_bed_path
from tuyere.io.snapshots import list_snapshots

SMALL = ["--set", "particles.count=300", "--set", "settle.max_time=1.5"]


def tuyere(*args, **kw):
    env = {**os.environ, "TUYERE_CACHE": kw.pop("cache")}
    return subprocess.Popen([sys.executable, "-m", "tuyere", *args], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def test_settle_only_writes_the_summary(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "bed"
    main(["run", "tiny", "--settle-only", "--out", str(out), "--quiet", *SMALL])
    s = json.loads((out / "summary.json").read_text())
    for key in ("particles", "bed_height_m", "solid_fraction_bulk", "mean_coordination", "settle_sim_time_s",
                "wall_time_s"):
        assert key in s
    assert s["particles"] == 300 and s["stage"] == "settled"
    assert 0.05 < s["bed_height_m"] < 0.2 and 0 < s["solid_fraction_bulk"] < 0.75  # 300 spheres: a thin bed
    assert (out / "settled.h5").is_file() and (out / "settled.png").is_file()
    assert not (out / "checkpoint.h5").exists()
    # the bed came to rest: a later run of the same case takes it from the cache instead of settling
    cached = settled_bed_path(load_case("tiny", [o for o in SMALL if o != "--set"]))
    assert s["settled"] and cached.read_bytes() == (out / "settled.h5").read_bytes()


def test_ctrl_c_leaves_a_checkpoint_that_resume_continues(tmp_path):
    out = tmp_path / "bed"
    long = ["--set", "settle.kinetic_energy_threshold=1e-15", "--set", "settle.max_time=4"]  # never settles early
    proc = tuyere("run", "tiny", "--settle-only", "--out", str(out), "--quiet", *SMALL, *long, cache=str(tmp_path))
    deadline = time.time() + 120
    while not (out / "checkpoint.h5").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the bed settled before the interrupt arrived")
    assert proc.returncode == 130, err
    assert "--resume" in err and "Traceback" not in err
    assert (out / "checkpoint.h5").is_file()
    assert json.loads((out / "summary.json").read_text())["stage"] == "settling"
    main(["run", "--resume", str(out), "--quiet"])
    assert json.loads((out / "summary.json").read_text())["stage"] == "settled"


def test_blast_resume_and_export(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "run"
    blast = [*SMALL, "--set", "time.end=0.06", "--set", "time.checkpoint_interval=0.02",
             "--set", "morphology.window=[0.0, 0.06]"]
    proc = tuyere("run", "tiny", "--out", str(out), "--quiet", *blast, cache=str(tmp_path / "cache"))
    deadline = time.time() + 300
    while len(list_snapshots(out)) < 2 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    proc.kill()  # no chance to clean up: the last checkpoint pair must still be consistent
    proc.wait()
    summary = json.loads((out / "summary.json").read_text())
    if summary["stage"] == "done":
        pytest.skip("the run finished before the kill")
    main(["run", "--resume", str(out), "--quiet"])
    s = json.loads((out / "summary.json").read_text())
    assert s["stage"] == "done" and s["simulated_s"] == pytest.approx(0.06)
    times = [json.loads(json.dumps(t)) for t, _ in s["bed_pressure_drop_pa"]]
    assert times == sorted(set(times))  # every frame once, in order, across the resume
    assert len(list_snapshots(out)) == 4 and len(list_snapshots(out, "g")) == 4
    assert s["momentum_to_gas_Ns"] == pytest.approx([-m for m in s["momentum_to_particles_Ns"]], rel=1e-9)
    assert (out / "morphology" / "morphology.json").is_file() and (out / "frames.png").is_file()
    main(["export", "vtk", str(out)])
    assert (out / "vtk" / "particles.pvd").is_file() and (out / "vtk" / "gas.pvd").is_file()
    assert len(list((out / "vtk").glob("gas_*.vtr"))) == 4


def test_cached_settle_continues_a_killed_settle(tmp_path, monkeypatch):
    """A settle into the cache that was killed resumes from its checkpoint instead of starting over."""
    from tuyere import runner
    from tuyere.case import load_case
    from tuyere.io.cache import settled_bed_path
    from tuyere.particles import pack, save_state

    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path))
    case = load_case("tiny")
    tmp_dir = settled_bed_path(case).parent / f".settle-{settled_bed_path(case).stem}"
    tmp_dir.mkdir(parents=True)
    state = pack(case)
    state.time = 0.123  # as if 0.123 s had been settled before the kill
    save_state(tmp_dir / runner.CHECKPOINT, state)

    seen = {}

    class Stop(Exception):
        pass

    def fake_settle_bed(case, run_dir, *, quiet=False, state=None):
        seen["time"], seen["dir"] = None if state is None else state.time, run_dir
        raise Stop

    monkeypatch.setattr(runner, "settle_bed", fake_settle_bed)
    with pytest.raises(Stop):
        runner.cached_settled_bed(case, quiet=True)
    assert seen == {"time": 0.123, "dir": tmp_dir}
    assert (tmp_dir / runner.CHECKPOINT).is_file()  # the checkpoint was kept, not cleared


def test_blast_from_a_given_bed_with_other_contact(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    bed = tmp_path / "bed"
    main(["run", "tiny", "--settle-only", "--out", str(bed), "--quiet", *SMALL])
    out = tmp_path / "run"
    # rolling friction changes the settled-bed key: without --bed this would settle a new bed
    main(["run", "tiny", "--bed", str(bed / "settled.h5"), "--out", str(out), "--quiet", "--json", *SMALL,
          "--set", "contact.rolling_friction=0.0", "--set", "time.end=0.02", "--set", "morphology.window=[0, 0.02]"])
    s = json.loads((out / "summary.json").read_text())
    settled = json.loads((bed / "summary.json").read_text())
    assert s["stage"] == "done" and s["settled_bed"] == str(bed / "settled.h5")
    assert s["bed_height_m"] == settled["bed_height_m"] and s["particles"] == settled["particles"]
    # nothing settled for the other contact: the cache holds only the settle-only run's bed
    kept = list((tmp_path / "cache" / "settled").iterdir())
    assert len(kept) == 1 and kept[0].read_bytes() == (bed / "settled.h5").read_bytes()


@pytest.mark.parametrize("extra, message", [
    (["--bed", "missing.h5"], "--bed missing.h5: no such file"),
    (["--bed", __file__], "not a readable particle state"),
    (["--bed", "BED", "--settle-only"], "--bed FILE and --settle-only exclude each other"),
    (["--bed", "BED", "--set", "particles.diameter=0.03"], "the case has"),
])
def test_bad_bed_one_line_exit_2(extra, message, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    bed = tmp_path / "bed"
    if "BED" in extra:
        main(["run", "tiny", "--settle-only", "--out", str(bed), "--quiet", *SMALL])
        capsys.readouterr()
    args = [str(bed / "settled.h5") if a == "BED" else a for a in extra]
    with pytest.raises(SystemExit) as exc:
        main(["run", "tiny", "--out", str(tmp_path / "run"), "--quiet", *SMALL, *args])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and message in err and err.count("\n") == 1
    assert not (tmp_path / "run").exists()
