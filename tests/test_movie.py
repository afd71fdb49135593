"""The blast as a movie (`tuyere movie`, `tuyere bench movie`) on a short `tiny` blast."""

import json
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from conftest import blast_tiny
from tuyere.case import load_case
from tuyere.cli import main
from tuyere.io.snapshots import list_snapshots

#: a 300-sphere tiny bed blown for 0.1 s: 6 snapshots (t = 0, 0.02, ..., 0.1 s) with their gas
BLAST = ["particles.count=300", "settle.max_time=1.5", "time.end=0.1", "time.checkpoint_interval=0.05",
         "morphology.window=[0, 0.1]"]


@pytest.fixture(scope="module")
def blasted(tmp_path_factory):
    """A finished short blast, no movie."""
    return blast_tiny(tmp_path_factory.mktemp("movie"), BLAST)


@pytest.fixture
def run(blasted, tmp_path):
    """A copy of the blast to write into."""
    shutil.copytree(blasted, tmp_path / "run")
    return tmp_path / "run"


def _exit_and_err(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    return exc.value.code, capsys.readouterr().err


def _mp4_frames(path) -> int:
    out = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0", "-show_entries",
                          "stream=nb_read_frames,codec_name", "-of", "json", str(path)],
                         capture_output=True, text=True, check=True)
    stream = json.loads(out.stdout)["streams"][0]
    assert stream["codec_name"] == "h264"
    return int(stream["nb_read_frames"])


@pytest.mark.skipif(shutil.which("ffprobe") is None or shutil.which("ffmpeg") is None, reason="no ffmpeg/ffprobe")
def test_movie_has_one_frame_per_snapshot_and_decodes(run, capsys):
    snaps = list_snapshots(run)
    assert len(snaps) == 6
    main(["movie", str(run)])
    assert f"movie: {run / 'movie.mp4'} (6 frames" in capsys.readouterr().out
    assert _mp4_frames(run / "movie.mp4") == len(snaps)
    rec = json.loads((run / "summary.json").read_text())["movie"]
    assert rec["frames"] == 6 and rec["container"] == "mp4"
    from tuyere.io.rundir import file_sha256

    assert rec["sha256"] == file_sha256(run / "movie.mp4")
    assert not list(run.glob(".movie-*"))  # the frames' folder is gone
    main(["movie", str(run), "--fps", "5"])  # the run's own movie is written again
    assert _mp4_frames(run / "movie.mp4") == len(snaps)


def test_frames_are_the_same_from_one_worker_or_two(blasted, tmp_path):
    """Parallel rendering changes no pixel and no order: each frame of 2 workers equals the one of 1,
    and frame i carries snapshot i's time (its colours differ from frame to frame as the bed moves)."""
    from tuyere.movie import render_frames

    case = load_case(blasted / "case.toml", force=True)
    snaps = list_snapshots(blasted)
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    one = render_frames(snaps, tmp_path / "one", case, workers=1)
    two = render_frames(snaps, tmp_path / "two", case, workers=2)
    assert [p.name for p in one] == [p.name for p in two] == [f"frame_{i:06d}.png" for i in range(len(snaps))]
    images = [np.asarray(Image.open(p)) for p in one]
    for a, b in zip(one, two):
        assert np.array_equal(np.asarray(Image.open(a)), np.asarray(Image.open(b))), a.name
    assert len({im.shape for im in images}) == 1 and images[0].shape[0] % 2 == 0 and images[0].shape[1] % 2 == 0
    assert not np.array_equal(images[0], images[-1])


def test_without_an_encoder_the_movie_is_a_gif(run, monkeypatch, capsys):
    """No ffmpeg where matplotlib looks for it: an animated GIF of one frame per snapshot."""
    import matplotlib

    monkeypatch.setitem(matplotlib.rcParams, "animation.ffmpeg_path", str(run / "no-such-ffmpeg"))
    main(["movie", str(run)])
    assert not (run / "movie.mp4").exists()
    with Image.open(run / "movie.gif") as gif:
        assert gif.format == "GIF" and gif.n_frames == len(list_snapshots(run))
    assert json.loads((run / "summary.json").read_text())["movie"]["container"] == "gif"


def test_bad_input_is_one_line_exit_2(run, tmp_path, capsys):
    code, err = _exit_and_err(["movie", str(tmp_path / "nowhere")], capsys)
    assert code == 2 and err == f"error: {tmp_path / 'nowhere'}: not a tuyere run folder (no summary.json)\n"
    empty = tmp_path / "settled-only"
    empty.mkdir()
    shutil.copy(run / "summary.json", empty)
    code, err = _exit_and_err(["movie", str(empty)], capsys)
    assert code == 2 and str(empty / "snapshots") in err and "no particle snapshots" in err and err.count("\n") == 1


def test_a_movie_the_user_made_is_never_overwritten(run, capsys):
    mine = run / "movie.mp4"
    mine.write_bytes(b"my own cut")
    code, err = _exit_and_err(["movie", str(run)], capsys)
    assert code == 2 and str(mine) in err and "--out" in err and err.count("\n") == 1
    assert mine.read_bytes() == b"my own cut"
    code, err = _exit_and_err(["movie", str(run), "--out", str(mine)], capsys)
    assert code == 2 and "exists" in err and mine.read_bytes() == b"my own cut"
    assert "movie" not in json.loads((run / "summary.json").read_text())


def test_bench_movie_json(blasted, capsys):
    main(["bench", "movie", str(blasted), "--json", "--workers", "1"])
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == len(list_snapshots(blasted)) and out["workers"] == 1
    assert out["render_s"] > 0 and out["frames_per_s"] == pytest.approx(out["frames"] / out["render_s"], rel=0.01)
    assert out["machine"]["cores"] >= 1 and "load_average_1min" in out
    assert not (blasted / "movie.mp4").exists() and not list(blasted.glob(".movie-*"))


def test_gas_arrows_average_over_z_or_take_one_layer():
    """A field of (1, 2) m/s on layer 0 and (3, 4) on layer 1: the thickness average is (2, 3) at every
    arrow, layer 1's is (3, 4); the arrows sit on cell centres inside the view, at most ARROWS_ACROSS across."""
    from tuyere.morphology.render import View
    from tuyere.movie import ARROWS_ACROSS, gas_arrows

    u = np.zeros((60, 40, 2, 3))
    u[:, :, 0, :2] = (1.0, 2.0)
    u[:, :, 1, :2] = (3.0, 4.0)
    spacing, origin = np.array([0.01, 0.01, 0.02]), np.zeros(3)
    view = View(0.0, 0.3, 0.0, 0.2, 300, 200)
    x, y, ux, uy, step = gas_arrows(u, spacing, origin, view)
    assert np.all(ux == 2.0) and np.all(uy == 3.0)
    assert x.shape[0] <= ARROWS_ACROSS and x.min() >= 0 and x.max() <= 0.3 and y.max() <= 0.2
    centre = x / 0.01 - 0.5
    assert np.allclose(centre, np.round(centre)) and step == pytest.approx(0.02)
    _, _, ux, uy, _ = gas_arrows(u, spacing, origin, view, z=0.03)
    assert np.all(ux == 3.0) and np.all(uy == 4.0)


# ---------------------------------------------------------------- the bed's history

def test_history_matches_the_summary(blasted):
    """history.json, written at the end of the blast, holds summary.json's [t, dp] pairs as they are,
    the bed's weight per area rho_p phi g H from its bed figures, one kinetic energy per snapshot at the
    snapshot's time, the morphology window and the stable start."""
    from tuyere.constants import STANDARD_GRAVITY
    from tuyere.io.snapshots import read_particle_snapshot

    s = json.loads((blasted / "summary.json").read_text())
    h = json.loads((blasted / "history.json").read_text())
    assert [[t, dp] for t, dp in zip(h["time_s"], h["bed_pressure_drop_pa"])] == s["bed_pressure_drop_pa"]
    case = load_case(blasted / "case.toml", force=True)
    assert h["bed_weight_per_area_pa"] == pytest.approx(
        case.particles.density * s["solid_fraction_bulk"] * STANDARD_GRAVITY * s["bed_height_m"], rel=1e-12)
    snaps = list_snapshots(blasted)
    assert h["kinetic_energy_time_s"] == [read_particle_snapshot(p)["time"] for p in snaps]
    assert len(h["kinetic_energy_j"]) == len(snaps) and all(e >= 0 for e in h["kinetic_energy_j"])
    assert h["morphology_window_s"] == [0.0, 0.1] and h["stable_from_s"] == s.get("void_stable_from_s")
    with Image.open(blasted / "history.png") as im:
        assert im.format == "PNG"
    assert str(blasted / "history.png") in s["pictures"]


def test_kinetic_energy_of_spheres_and_of_clumps():
    """1/2 m v^2 by hand: spheres of r = 10 mm at 1 and 2 m/s, rho 1000 kg/m^3, give
    1/2 * 1000 * (4/3) pi 1e-6 * (1 + 4) J; a clump is counted once, by its volume and centre velocity
    (its two overlapping sub-spheres ignored): 1/2 * 1000 * 2e-6 * 9 J."""
    from tuyere.history import kinetic_energy

    spheres = {"radius": np.array([0.01, 0.01]), "velocity": np.array([[1.0, 0, 0], [0, 2.0, 0]])}
    assert kinetic_energy(spheres, 1000.0) == pytest.approx(0.5 * 1000 * 4 / 3 * np.pi * 1e-6 * 5, rel=1e-12)
    clump = {**spheres, "bodies": {"volume": np.array([2e-6]), "velocity": np.array([[0, 0, 3.0]])}}
    assert kinetic_energy(clump, 1000.0) == pytest.approx(0.5 * 1000 * 2e-6 * 9, rel=1e-12)


def test_bed_weight_per_area():
    """rho_p phi g H: 1000 kg/m^3 at phi = 0.6 over 0.5 m is 2943 Pa (g = 9.81 m/s^2); None without phi or H."""
    from tuyere.history import bed_weight_per_area

    assert bed_weight_per_area(1000.0, 0.6, 0.5) == pytest.approx(2943.0, rel=1e-12)
    assert bed_weight_per_area(1000.0, None, 0.5) is None and bed_weight_per_area(1000.0, 0.6, None) is None
