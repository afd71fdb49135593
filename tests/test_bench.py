"""`tuyere bench coupled --from RUN`: the timed segment starts at the run's last checkpoint; `tuyere bench dem
--bed FILE` times a given bed."""

import json

import pytest

from tuyere.cli import main

SMALL = ["--set", "particles.count=300", "--set", "settle.max_time=1.5"]


def test_bench_coupled_from_a_runs_checkpoint(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    run = tmp_path / "run"
    main(["run", "tiny", "--out", str(run), "--quiet", *SMALL, "--set", "time.end=0.04",
          "--set", "time.checkpoint_interval=0.02", "--set", "morphology.window=[0.0, 0.04]"])
    capsys.readouterr()
    main(["bench", "coupled", "--from", str(run), "--simulated", "0.01", "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert rep["particles"] == 300 and rep["case"] == "tiny" and rep["threads"] >= 1
    assert abs(rep["from_s"] - 0.04) < 1e-9  # the blast's end: its last checkpoint
    assert rep["simulated_s"] >= 0.01 and rep["coupling_steps"] >= 1 and rep["wall_s"] > 0
    assert rep["projected_wall_s_for_0.04s"] == rep["wall_s"] / rep["simulated_s"] * 0.04


def test_bench_coupled_from_a_folder_without_checkpoint_is_one_line(tmp_path, capsys):
    main(["cases", "show", "tiny"])
    (tmp_path / "case.toml").write_text(capsys.readouterr().out)
    with pytest.raises(SystemExit) as err:
        main(["bench", "coupled", "--from", str(tmp_path), "--json"])
    assert err.value.code == 2
    msg = capsys.readouterr().err
    assert "no checkpoint" in msg and msg.count("\n") == 1


def test_bench_dem_times_the_bed_it_is_given_and_refuses_another_cases(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    main(["run", "tiny", "--settle-only", "--out", str(tmp_path / "bed"), "--quiet", *SMALL])
    capsys.readouterr()
    bed = tmp_path / "bed" / "settled.h5"
    (tmp_path / "cache").rename(tmp_path / "gone")  # no cached bed: it must not settle one
    main(["bench", "dem", "--case", "tiny", *SMALL, "--bed", str(bed), "--steps", "20", "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert rep["particles"] == 300 and rep["steps"] == 20 and rep["particle_steps_per_s"] > 0
    assert not (tmp_path / "cache").exists()
    for args, words in ((["--bed", str(tmp_path / "none.h5")], "no such file"),
                        (["--bed", str(bed), "--set", "particles.count=400"], "settled.h5")):
        with pytest.raises(SystemExit) as err:
            main(["bench", "dem", "--case", "tiny", *SMALL, *args, "--steps", "20", "--json"])
        msg = capsys.readouterr().err
        assert err.value.code == 2 and words in msg and msg.count("\n") == 1


def test_bench_coupled_blasts_the_bed_it_is_given(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    main(["run", "tiny", "--settle-only", "--out", str(tmp_path / "bed"), "--quiet", *SMALL])
    capsys.readouterr()
    bed = tmp_path / "bed" / "settled.h5"
    (tmp_path / "cache").rename(tmp_path / "gone")  # no cached bed: it must not settle one
    main(["bench", "coupled", "--case", "tiny", *SMALL, "--bed", str(bed), "--simulated", "0.005", "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert rep["particles"] == 300 and rep["from_s"] == 0.0 and rep["coupling_steps"] >= 1
    assert not (tmp_path / "cache").exists()
    with pytest.raises(SystemExit) as err:
        main(["bench", "coupled", "--bed", str(bed), "--from", str(tmp_path / "bed"), "--json"])
    msg = capsys.readouterr().err
    assert err.value.code == 2 and "--bed and --from" in msg and msg.count("\n") == 1
