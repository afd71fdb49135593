"""Run directories end to end: settle, Ctrl-C, resume, blast, morphology, VTK export."""

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from tuyere.case import load_case
from tuyere.cli import main
from tuyere.io import rundir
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
    assert s["movie"]["frames"] == 4 and (out / s["movie"]["path"]).is_file()  # the resumed run's movie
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
    save_state(tmp_dir / rundir.SETTLE_CHECKPOINT, state)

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
    assert (tmp_dir / rundir.SETTLE_CHECKPOINT).is_file()  # the checkpoint was kept, not cleared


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


def test_a_zero_blast_from_a_still_bed_steps_the_gas_once_a_frame(tmp_path, monkeypatch):
    """Gas at rest has no Courant limit (an infinite stable step): the gas then steps once a frame, and a
    still bed under a 0 m/s blast keeps a pressure drop far below its weight per area (~2 kPa on tiny)."""
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "run"
    main(["run", "tiny", "--out", str(out), "--quiet", *SMALL, "--set", "blast.velocity=0",
          "--set", "time.end=0.04", "--set", "morphology.window=[0, 0.04]", "--no-movie"])
    s = json.loads((out / "summary.json").read_text())
    assert s["stage"] == "done" and s["simulated_s"] == pytest.approx(0.04)
    assert "movie" not in s and not list(out.glob("movie.*"))
    assert s["coupling_steps"] >= s["frames"] - 1
    assert max(abs(dp) for _, dp in s["bed_pressure_drop_pa"]) < 50.0


@pytest.mark.parametrize("extra, message", [
    (["--bed", "missing.h5"], "--bed missing.h5: no such file"),
    (["--bed", __file__], "not a readable particle state"),
    (["--bed", "BED", "--settle-only"], "--bed FILE and --settle-only exclude each other"),
    (["--bed", "BED", "--set", "particles.diameter=0.03"], "the case has"),
    (["--bed", "BED", "--set", "particles.count=299"], "a bed of 300 spheres, the case has particles.count = 299"),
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


# ---------------------------------------------------------------- a run killed at a checkpoint

BLAST = [o.split("=", 1)[0] + "=" + o.split("=", 1)[1] for o in SMALL if o != "--set"] + [
    "time.end=0.08", "time.checkpoint_interval=0.04", "morphology.window=[0, 0.08]"]


class _Killed(BaseException):
    """Stands for SIGKILL: nothing runs after it, not even the run's own error handling."""


@pytest.fixture(scope="module")
def killed_run(tmp_path_factory):
    """An uninterrupted blast, and the same blast killed right after its checkpoint of t = 0.04 s."""
    from tuyere import blast, runner

    root = tmp_path_factory.mktemp("killed")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TUYERE_CACHE", str(root / "cache"))
        case = load_case("tiny", BLAST)
        runner.blast_case(case, root / "whole", quiet=True)
        checkpoint = blast.BlastRun.checkpoint

        def kill_after_the_second(self, particles, gas):
            checkpoint(self, particles, gas)
            if self.meta["generation"] == 2:
                raise _Killed

        mp.setattr(blast.BlastRun, "checkpoint", kill_after_the_second)
        with pytest.raises(_Killed):
            runner.blast_case(case, root / "killed", quiet=True)
    # a killed process leaves its lock behind, naming a pid that is gone
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    (root / "killed" / "lock").write_text(f"{socket.gethostname()} {gone.pid}\n")
    return root


@pytest.fixture
def killed(killed_run, tmp_path, monkeypatch):
    import shutil

    monkeypatch.setenv("TUYERE_CACHE", str(killed_run / "cache"))
    run = tmp_path / "run"
    shutil.copytree(killed_run / "killed", run)
    return run


def _h5_equal(a, b):
    import h5py
    import numpy as np

    with h5py.File(a) as fa, h5py.File(b) as fb:
        assert set(fa) == set(fb)
        for name in fa:
            assert np.array_equal(fa[name][...], fb[name][...]), (a.name, name)
        assert set(fa.attrs) == set(fb.attrs)
        for key in fa.attrs:
            assert np.array_equal(fa.attrs[key], fb.attrs[key]), (a.name, key)


def test_resume_of_a_blast_killed_at_a_checkpoint_is_bit_for_bit(killed, killed_run, capsys):
    """The pressure AMG hierarchy outlives a step; without it in the checkpoint the resumed gas
    pressure differed by 3e-4 Pa at the next frame and particles by up to 1 m later."""
    assert json.loads((killed / "summary.json").read_text())["stage"] == "blasting"
    main(["run", "--resume", str(killed), "--quiet"])
    _assert_same_blast(killed, killed_run / "whole")


def _assert_same_blast(run, whole):
    """``run`` is the uninterrupted blast ``whole`` to the bit: its five snapshots of particles and gas,
    its bed pressure drop and the momentum it exchanged. Returns both summaries."""
    for kind in ("p", "g"):
        got, want = list_snapshots(run, kind), list_snapshots(whole, kind)
        assert [p.name for p in got] == [p.name for p in want] and len(want) == 5
        for a, b in zip(got, want):
            _h5_equal(a, b)
    s, w = (json.loads((d / "summary.json").read_text()) for d in (run, whole))
    assert s["bed_pressure_drop_pa"] == w["bed_pressure_drop_pa"]
    assert s["momentum_to_gas_Ns"] == w["momentum_to_gas_Ns"]
    return s, w


def test_a_finished_blast_extended_equals_the_longer_run_bit_for_bit(killed_run, tmp_path, capsys, monkeypatch):
    """`tuyere run --resume DIR --set time.end=T`: a blast that ended at 0.04 s, blown on to 0.08 s,
    is the blast that ran to 0.08 s in one go (its last checkpoint is written at its end)."""
    monkeypatch.setenv("TUYERE_CACHE", str(killed_run / "cache"))
    short = tmp_path / "short"
    main(["run", "tiny", "--out", str(short), "--quiet", *[a for o in BLAST for a in ("--set", o)],
          "--set", "time.end=0.04", "--set", "morphology.window=[0, 0.04]", "--no-movie"])
    assert json.loads((short / "summary.json").read_text())["stage"] == "done"
    code, err = _exit_and_err(["run", "--resume", str(short), "--quiet"], capsys)
    assert code == 2 and "already complete" in err and "time.end" in err
    for bad, words in ((["gas.cells=[8, 8, 1]"], "--set gas.cells: a resumed run takes only"),
                       (["time.end=0.03", "--set", "morphology.window=[0, 0.03]"], "the run has reached t = 0.04 s")):
        code, err = _exit_and_err(["run", "--resume", str(short), "--quiet", "--set", *bad], capsys)
        assert code == 2 and words in err and err.count("\n") == 1
    assert json.loads((short / "summary.json").read_text())["stage"] == "done"  # nothing changed by a refusal
    main(["run", "--resume", str(short), "--quiet", "--no-movie", "--set", "time.end=0.08",
          "--set", "morphology.window=[0, 0.08]"])
    s, w = _assert_same_blast(short, killed_run / "whole")
    assert s["stage"] == "done" and s["simulated_s"] == w["simulated_s"]
    assert s["void_depth_mm"] == w["void_depth_mm"] and s["void_height_mm"] == w["void_height_mm"]
    assert "time.end 0.04 s -> 0.08 s" in (short / "log.txt").read_text()
    (ext,) = s["extended"]
    assert ext["from_s"] == pytest.approx(0.04) and ext["to_s"] == 0.08 and "commit" in ext["provenance"]


@pytest.mark.parametrize("name", ["particles_2.h5", "gas_2.h5", "solver_2.h5"])
def test_damaged_checkpoint_file_is_refused_on_resume(killed, capsys, name):
    path = killed / "checkpoint" / name
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))
    code, err = _exit_and_err(["run", "--resume", str(killed), "--quiet"], capsys)
    assert code == 2 and f"{name}: damaged" in err and err.count("\n") == 1


@pytest.mark.parametrize("name", ["checkpoint/checkpoint.json", "summary.json"])
def test_truncated_json_is_one_line(killed, capsys, name):
    path = killed / name
    path.write_text(path.read_text()[:40])
    code, err = _exit_and_err(["run", "--resume", str(killed), "--quiet"], capsys)
    assert code == 2 and "damaged" in err and err.count("\n") == 1 and "Traceback" not in err


def _exit_and_err(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main(args)
    return exc.value.code, capsys.readouterr().err


def test_full_disk_is_one_line_exit_3_and_keeps_the_last_checkpoint(killed, capsys, monkeypatch):
    """ENOSPC segfaulted after 16 h5py tracebacks; now the write fails cleanly and resume continues."""
    import errno

    from tuyere.io import rundir

    before = (killed / "checkpoint" / "checkpoint.json").read_text()
    real = rundir.os.replace

    def full(src, dst):
        if "checkpoint" in str(dst):
            raise OSError(errno.ENOSPC, "No space left on device")
        real(src, dst)

    monkeypatch.setattr(rundir.os, "replace", full)
    code, err = _exit_and_err(["run", "--resume", str(killed), "--quiet"], capsys)
    assert code == 3 and err.count("\n") == 1
    assert "No space left on device" in err and "last good checkpoint is kept" in err
    assert (killed / "checkpoint" / "checkpoint.json").read_text() == before
    assert not list(killed.rglob("*.tmp"))
    monkeypatch.setattr(rundir.os, "replace", real)
    main(["run", "--resume", str(killed), "--quiet"])
    assert json.loads((killed / "summary.json").read_text())["stage"] == "done"


def test_second_writer_is_refused_naming_the_pid(killed, capsys, lock_holder):
    holder = lock_holder(killed)          # holds the OS lock, as a running writer does
    code, err = _exit_and_err(["run", "--resume", str(killed), "--quiet"], capsys)
    assert code == 2 and f"in use by process {holder.pid}" in err and err.count("\n") == 1
    code, err = _exit_and_err(["run", "tiny", "--out", str(killed), "--quiet"], capsys)
    assert code == 2 and f"--out {killed}: in use by process {holder.pid}" in err
    holder.kill()
    holder.wait()
    # the holder is gone: its lock is stale and taken over
    main(["run", "--resume", str(killed), "--quiet"])
    assert json.loads((killed / "summary.json").read_text())["stage"] == "done"
    assert not (killed / "lock").exists()


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="tells a zombie by /proc")
def test_resume_after_a_writer_killed_and_never_reaped(killed, capsys, lock_holder):
    """A SIGKILLed writer whose parent never waits (no init in a container, a driver script) is a
    zombie: os.kill(pid, 0) finds it, and the resume was refused; its OS lock is gone at once."""
    holder = lock_holder(killed)
    holder.send_signal(signal.SIGKILL)
    deadline = time.monotonic() + 10
    while open(f"/proc/{holder.pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z":
        assert time.monotonic() < deadline
        time.sleep(0.01)
    os.kill(holder.pid, 0)                # still "alive" to the old rule
    main(["run", "--resume", str(killed), "--quiet"])
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"warning: {(killed / 'lock').resolve()} named process "
                                                   f"{holder.pid} ") and err.rstrip().endswith("taken over")
    assert json.loads((killed / "summary.json").read_text())["stage"] == "done"
    assert holder.poll() is not None      # reaped only now


def test_lock_naming_a_live_unrelated_process_is_taken_over_in_one_line(killed, capsys):
    """A pid reused after a reboot or on a busy machine: alive, but holding no lock."""
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        (killed / "lock").write_text(f"{socket.gethostname()} {other.pid}\n")
        main(["run", "--resume", str(killed), "--quiet"])
        err = capsys.readouterr().err
        assert err == (f"warning: {(killed / 'lock').resolve()} named process {other.pid} on "
                       f"{socket.gethostname()}, which holds no lock on it (it is not writing this folder); "
                       "taken over\n")
        assert json.loads((killed / "summary.json").read_text())["stage"] == "done"
        assert other.poll() is None
    finally:
        other.kill()
        other.wait()


def test_two_resumes_started_at_the_same_moment_one_wins(killed, killed_run, tmp_path):
    """Both pass the checks before the lock at once; exactly one resumes, the other exits 2 in one line."""
    go = tmp_path / "go"
    start = ("import os, sys, time\n"
             "from tuyere.cli import main\n"
             "while not os.path.exists(sys.argv[1]):\n"
             "    time.sleep(0.0005)\n"
             "main(sys.argv[2:])\n")
    env = dict(os.environ, TUYERE_CACHE=str(killed_run / "cache"))
    runs = [subprocess.Popen([sys.executable, "-c", start, str(go), "run", "--resume", str(killed), "--quiet"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) for _ in range(2)]
    time.sleep(3)                         # both imported and waiting
    go.write_text("")
    out = [r.communicate(timeout=600) for r in runs]
    codes = sorted(r.returncode for r in runs)
    assert codes == [0, 2], out
    winner, loser = (runs[0], out[1]) if runs[0].returncode == 0 else (runs[1], out[0])
    assert loser[1].count("\n") == 1 and loser[1].startswith(f"error: {killed}: in use by process {winner.pid} ")
    assert json.loads((killed / "summary.json").read_text())["stage"] == "done"
    assert not (killed / "lock").exists()


def test_unwritable_cache_is_skipped_with_a_warning(tmp_path, monkeypatch, capsys):
    """A read-only cache lost a finished settle (settle-only) or stopped a blast with a traceback."""
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "file" / "cache"))  # under a file: never writable
    out = tmp_path / "bed"
    main(["run", "tiny", "--settle-only", "--out", str(out), "--quiet", *SMALL])
    err = capsys.readouterr().err
    assert err.startswith("warning: the settled bed was not kept in the cache") and err.count("\n") == 1
    assert json.loads((out / "summary.json").read_text())["stage"] == "settled" and (out / "settled.h5").is_file()
    run = tmp_path / "run"
    main(["run", "tiny", "--out", str(run), "--quiet", *SMALL, "--set", "time.end=0.02",
          "--set", "morphology.window=[0, 0.02]"])
    err = capsys.readouterr().err
    assert err.startswith("warning: the settled-bed cache is skipped") and err.count("\n") == 1
    s = json.loads((run / "summary.json").read_text())
    assert s["stage"] == "done" and s["settled_bed"] == str(run / "settle" / "settled.h5")


def test_unwritable_out_is_one_line_exit_3(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    code, err = _exit_and_err(["run", "tiny", "--out", str(tmp_path / "file" / "run"), "--quiet"], capsys)
    assert code == 3 and err.startswith("error: cannot write") and err.count("\n") == 1


@pytest.mark.parametrize("change, words", [
    ("position", "position: shape"), ("nan", "not finite"), ("strings", "radius: dtype")])
def test_bad_bed_arrays_one_line_exit_2(tmp_path, monkeypatch, capsys, change, words):
    """--bed files of wrong-shaped positions, NaN positions or string radii gave tracebacks."""
    from dataclasses import replace

    import h5py
    import numpy as np

    from tuyere.particles import load_state, save_state

    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    main(["run", "tiny", "--settle-only", "--out", str(tmp_path / "bed"), "--quiet", *SMALL])
    capsys.readouterr()
    st = load_state(tmp_path / "bed" / "settled.h5")
    bed = tmp_path / "bad.h5"
    if change == "strings":
        save_state(bed, st)
        with h5py.File(bed, "r+") as f:
            del f["radius"]
            f["radius"] = np.array(["0.01"] * st.count, dtype="S8")
    else:
        pos = st.position[:, :2].copy() if change == "position" else np.full_like(st.position, np.nan)
        save_state(bed, replace(st, position=pos))
    code, err = _exit_and_err(["run", "tiny", "--bed", str(bed), "--out", str(tmp_path / "run"), "--quiet", *SMALL],
                              capsys)
    assert code == 2 and str(bed) in err and err.count("\n") == 1
    assert words in err or "damaged" in err
    assert not (tmp_path / "run").exists()


def test_settled_bed_key_follows_the_physics_and_the_packing_code(monkeypatch, tmp_path):
    """The key held __version__, unchanged over 119 commits: a kernel change kept serving old beds."""
    from tuyere.io import cache

    case = load_case("tiny")
    key = cache.settled_bed_key(case)
    for other in (["particles.seed=2"], ["contact.rolling_friction=0.1"], ["dem.settle_step=4e-5"],
                  ["settle.kinetic_energy_threshold=1e-7"]):
        assert cache.settled_bed_key(load_case("tiny", other)) != key, other
    for same in (["blast.velocity=60"], ["gas.cells=[30, 45, 2]"], ["time.end=0.6"], ["dem.step=4e-5"],
                 ['name="other"']):
        assert cache.settled_bed_key(load_case("tiny", same)) == key, same
    kernels = tmp_path / "particles"
    kernels.mkdir()
    (kernels / "_kernels.py").write_text("HERTZ = 4 / 3\n")
    monkeypatch.setattr(cache, "__file__", str(tmp_path / "io" / "cache.py"))  # the package root is tmp_path
    cache.packing_version.cache_clear()
    try:
        before = cache.packing_version(("particles",))
        (kernels / "_kernels.py").write_text("HERTZ = 4 / 3  # changed\n")
        cache.packing_version.cache_clear()
        assert cache.packing_version(("particles",)) != before
    finally:
        cache.packing_version.cache_clear()


def test_missing_checkpoint_file_is_named(killed, capsys):
    (killed / "checkpoint" / "gas_2.h5").unlink()
    code, err = _exit_and_err(["run", "--resume", str(killed), "--quiet"], capsys)
    assert code == 2 and "gas_2.h5: missing; checkpoint.json names generation 2" in err and err.count("\n") == 1


def test_finished_runs_are_not_run_again(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    out = tmp_path / "bed"
    main(["run", "tiny", "--settle-only", "--out", str(out), "--quiet", *SMALL])
    capsys.readouterr()
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    for args, words in ((["run", "--resume", str(out)], "already complete (stage 'settled')"),
                        (["run", "tiny", "--out", str(out), *SMALL], "already holds a run (use --resume"),
                        (["run", "tiny", "--resume", str(out)], "--resume DIR takes no CASE")):
        code, err = _exit_and_err([*args, "--quiet"], capsys)
        assert code == 2 and words in err and err.count("\n") == 1, err
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before


def test_bed_of_other_walls_is_one_line(tmp_path, monkeypatch, capsys):
    """A bed of a periodic slot lacks the wall history of the front and back walls: the DEM raised ValueError."""
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    main(["run", "tiny", "--settle-only", "--out", str(tmp_path / "bed"), "--quiet", *SMALL])
    capsys.readouterr()
    code, err = _exit_and_err(["run", "tiny", "--bed", str(tmp_path / "bed" / "settled.h5"), "--out",
                               str(tmp_path / "run"), "--quiet", *SMALL, "--set", "walls.front_back=true"], capsys)
    assert code == 2 and "walls, the case's slot has" in err and err.count("\n") == 1


def test_resume_after_ctrl_c_between_checkpoints_is_bit_for_bit(killed_run, tmp_path, monkeypatch):
    """Ctrl-C checkpoints at any coupling step, off the checkpoint schedule; resuming from it is exact too."""
    import threading
    from contextlib import contextmanager

    from tuyere import runner
    from tuyere.coupling.stepper import CoupledStepper

    monkeypatch.setenv("TUYERE_CACHE", str(killed_run / "cache"))
    flag = threading.Event()
    advance = CoupledStepper.advance
    calls = []

    def counted(self, *args, **kw):
        calls.append(1)
        if len(calls) == 7:
            flag.set()  # as the first Ctrl-C does
        return advance(self, *args, **kw)

    monkeypatch.setattr(CoupledStepper, "advance", counted)
    monkeypatch.setattr(runner, "interrupt_flag", contextmanager(lambda: (yield flag)))
    run = tmp_path / "run"
    with pytest.raises(runner.Interrupted):
        runner.blast_case(load_case("tiny", BLAST), run, quiet=True)
    monkeypatch.setattr(runner, "interrupt_flag", contextmanager(lambda: (yield threading.Event())))
    t = json.loads((run / "checkpoint" / "checkpoint.json").read_text())["time"]
    assert 0 < t < 0.08 and abs(t - 0.04) > 1e-9  # off the 0.04 s schedule
    runner.resume(run, quiet=True)
    for kind in ("p", "g"):
        for a, b in zip(list_snapshots(run, kind), list_snapshots(killed_run / "whole", kind), strict=True):
            _h5_equal(a, b)


def test_checkpoint_of_an_older_tuyere_resumes_with_a_warning(killed, capsys):
    """A run started before checksums and solver state (a long run, upgraded mid-way) is not lost."""
    meta_file = killed / "checkpoint" / "checkpoint.json"
    meta = json.loads(meta_file.read_text())
    del meta["sha256"]
    meta_file.write_text(json.dumps(meta))
    (killed / "checkpoint" / "solver_2.h5").unlink()
    main(["run", "--resume", str(killed), "--quiet"])
    err = capsys.readouterr().err
    assert "a checkpoint of an older tuyere" in err and "not bit for bit" in err and err.count("\n") == 1
    assert json.loads((killed / "summary.json").read_text())["stage"] == "done"


def test_full_disk_at_the_end_of_a_settle_keeps_its_checkpoint(tmp_path, monkeypatch, capsys):
    import errno

    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    real = rundir.os.replace

    def full(src, dst):
        if str(dst).endswith("settled.h5"):
            raise OSError(errno.ENOSPC, "No space left on device")
        real(src, dst)

    monkeypatch.setattr(rundir.os, "replace", full)
    out = tmp_path / "bed"
    code, err = _exit_and_err(["run", "tiny", "--settle-only", "--out", str(out), "--quiet", *SMALL], capsys)
    assert code == 3 and err.count("\n") == 1 and "settled.h5: No space left on device" in err
    assert f"tuyere run --resume {out}" in err and (out / rundir.SETTLE_CHECKPOINT).is_file()
    monkeypatch.setattr(rundir.os, "replace", real)
    main(["run", "--resume", str(out), "--quiet"])
    assert json.loads((out / "summary.json").read_text())["stage"] == "settled"
