"""A run you can look at: the gas fields as maps, the bed's history, the void on the movie, and the run's page
(`tuyere.fieldmaps`, `tuyere.history`, `tuyere.movie`, `tuyere.report.run_page`, ``tuyere fields``/``view``)."""

import json
import shutil
import webbrowser

import numpy as np
import pytest
from PIL import Image

from conftest import blast_tiny
from tuyere.case import load_case
from tuyere.cli import main
from tuyere.errors import CaseError
from tuyere.fieldmaps import FIELDS, field_names, particle_velocity_in_cells, plane_maps
from tuyere.io.snapshots import list_snapshots, snapshot_times
from tuyere.report.browser import check_page, find_chromium

#: a 300-sphere tiny bed blown for 0.1 s, the void measured over its second half: 6 snapshots (t = 0, 0.02,
#: ..., 0.1 s) with their gas, three before the window
BLAST = ["particles.count=300", "settle.max_time=1.5", "time.end=0.1", "time.checkpoint_interval=0.05",
         "morphology.window=[0.06, 0.1]"]


@pytest.fixture(scope="module")
def blasted(tmp_path_factory):
    """A finished short blast with its movie, maps and page, as `tuyere run` leaves it."""
    return blast_tiny(tmp_path_factory.mktemp("page"), BLAST, movie=True)


@pytest.fixture
def run(blasted, tmp_path):
    shutil.copytree(blasted, tmp_path / "run")
    return tmp_path / "run"


def _json(path):
    return json.loads(path.read_text())


# ------------------------------------------------------------------ the laws of the maps

def test_the_particle_velocity_of_a_cell_is_its_volume_weighted_mean():
    """Two spheres in cell 0, radii 1 and 2 mm moving at 1 and 0 m/s along x: v_p = 1 / (1 + 8) m/s there;
    cell 1 holds no centre and stays NaN; the particle volume per cell is (4/3) pi (r1^3 + r2^3)."""
    snap = {"position": np.array([[0.1, 0.5, 0.5], [0.4, 0.5, 0.5]]), "velocity": np.array([[1.0, 0, 0], [0, 0, 0]]),
            "radius": np.array([1e-3, 2e-3])}
    vp, vol = particle_velocity_in_cells(snap, (2, 1, 1), np.array([0.5, 1.0, 1.0]), np.zeros(3))
    assert vp[0, 0, 0] == pytest.approx([1 / 9, 0, 0], rel=1e-12)
    assert np.isnan(vp[1, 0, 0]).all()
    assert vol[0, 0, 0] == pytest.approx(4 / 3 * np.pi * 9e-9, rel=1e-12) and vol[1, 0, 0] == 0


def test_slip_is_the_gas_velocity_less_the_particles_and_blank_without_particles():
    """A uniform gas of (3, 4, 0) m/s over particles at rest in the first column: slip 5 m/s there (|u|),
    NaN in the empty column; the mean over z ignores the empty layer; the layer at a z takes that layer."""
    shape, spacing = (2, 1, 2), np.array([0.5, 1.0, 0.5])
    u = np.broadcast_to(np.array([3.0, 4.0, 0.0]), shape + (3,)).copy()
    gas = {"eps": np.full(shape, 0.4), "u": u, "p": np.arange(4.0).reshape(shape)}
    snap = {"position": np.array([[0.1, 0.5, 0.1]]), "velocity": np.zeros((1, 3)), "radius": np.array([1e-3])}
    maps = plane_maps(gas, ["slip", "speed", "p"], spacing=spacing, origin=np.zeros(3), snapshot=snap)
    assert maps["slip"][0, 0] == pytest.approx(5.0) and np.isnan(maps["slip"][1, 0])
    assert maps["speed"] == pytest.approx(np.full((2, 1), 5.0))
    assert maps["p"][:, 0] == pytest.approx([0.5, 2.5])  # the mean of each column's two layers
    top = plane_maps(gas, ["p"], spacing=spacing, origin=np.zeros(3), z=0.9)
    assert top["p"][:, 0] == pytest.approx([1.0, 3.0])


def test_a_laminar_gas_has_no_turbulence_maps():
    assert field_names(load_case("tiny")) == list(FIELDS)
    assert field_names(load_case("tiny", ["gas.turbulence=laminar"])) == ["eps", "speed", "p", "slip"]


# ------------------------------------------------------------------ a run's maps, history and movie

def test_the_maps_have_the_grids_shape_and_their_units_in_their_metadata(blasted):
    case = load_case(blasted / "case.toml", force=True)
    nx, ny = case.gas.cells[0], case.gas.cells[1]
    meta = _json(blasted / "fields" / "fields.json")
    assert [m["name"] for m in meta["maps"]] == field_names(case)
    assert meta["window_s"] == pytest.approx([0.06, 0.1]) and meta["snapshots"] == 3
    arrays = np.load(blasted / "fields" / "fields.npz")
    assert arrays["x"].shape == (nx,) and arrays["y"].shape == (ny,)
    for m in meta["maps"]:
        assert m["shape"] == [nx, ny] and m["units"] == FIELDS[m["name"]][1]
        png = Image.open(blasted / "fields" / m["file"])
        assert png.text["field"] == m["name"] and png.text["units"] == m["units"]
        assert png.text["shape"] == f"{nx}x{ny}" and "0.06-0.1 s" in png.text["time"]
        a = arrays[m["name"]]
        assert a.shape == (nx, ny)
        assert np.nanmin(a) == pytest.approx(m["min"]) and np.nanmax(a) == pytest.approx(m["max"])
    eps = arrays["eps"]
    assert np.all((eps > 0) & (eps <= 1))  # a void fraction
    assert np.all(arrays["speed"] >= 0) and np.nanmin(arrays["slip"]) >= 0
    # the jet: the fastest gas leaves the tuyere's mouth, in the cells in front of its tip
    ix, iy = np.unravel_index(np.argmax(arrays["speed"]), arrays["speed"].shape)
    assert abs(arrays["y"][iy] - case.tuyere.axis_height) <= case.tuyere.side
    summary = _json(blasted / "summary.json")
    assert all(str(blasted / "fields" / f"{n}.png") in summary["pictures"] for n in field_names(case))


def test_the_history_matches_the_summary_and_the_morphology(blasted):
    h, s = _json(blasted / "history.json"), _json(blasted / "summary.json")
    assert [[t, dp] for t, dp in zip(h["time_s"], h["bed_pressure_drop_pa"])] == s["bed_pressure_drop_pa"]
    assert h["stable_from_s"] == s.get("void_stable_from_s")
    assert h["kinetic_energy_time_s"] == pytest.approx(snapshot_times(list_snapshots(blasted)))
    # each frame's own void, the three before the window included: every one lies inside the void of
    # "white in any window frame" (P > 0 %), so none of the window's frames is larger than it
    m = _json(blasted / "morphology" / "morphology.json")
    assert h["void_time_s"] == pytest.approx(h["kinetic_energy_time_s"])
    assert len(h["void_area_mm2"]) == len(h["void_depth_mm"]) == 6
    window = np.array(h["void_area_mm2"][3:])
    assert np.all(window <= m["levels"]["0"]["area_mm2"] + 1e-9)
    assert np.all(np.array(h["void_area_mm2"]) >= 0)


def test_the_movie_draws_the_void_from_the_window_start_on(blasted, tmp_path):
    """The frames before the morphology window are the same with or without the void; its last frame is not
    (the void's boundary is drawn over it)."""
    from tuyere.fieldmaps import void_boundary
    from tuyere.movie import render_frames

    case = load_case(blasted / "case.toml", force=True)
    snaps = list_snapshots(blasted)
    void = void_boundary(blasted)
    assert void is not None and void.any()
    (tmp_path / "with").mkdir()
    (tmp_path / "without").mkdir()
    a = render_frames(snaps, tmp_path / "with", case, workers=1, void=void, vmax=1.0)
    b = render_frames(snaps, tmp_path / "without", case, workers=1, vmax=1.0)
    same = [np.array_equal(np.asarray(Image.open(x)), np.asarray(Image.open(y))) for x, y in zip(a, b)]
    assert same[:3] == [True] * 3 and not any(same[3:])


# ------------------------------------------------------------------ the page

def test_the_page_holds_everything_inline(blasted):
    text = (blasted / "report.html").read_text()
    assert "http://" not in text and "https://" not in text and ' src="data:video/mp4;base64,' in text
    for section in ("The void", "The blast as a movie", "The gas", "The bed's history", "Case file",
                    "What made this run", "Closure check"):
        assert section in text
    s = _json(blasted / "summary.json")
    assert s["page"] == str(blasted / "report.html") and s["provenance"]["machine"]["cores"] >= 1
    assert s["outputs"]["report.html"]


@pytest.mark.skipif(find_chromium() is None, reason="chromium not installed (apt-get install -y chromium)")
def test_the_page_loads_in_headless_chromium_its_movie_plays_and_every_image_decodes(blasted, tmp_path):
    res = check_page(blasted / "report.html", tmp_path / "shot.png", window=(1280, 1800))
    n = 2 + len(field_names(load_case(blasted / "case.toml", force=True))) + len(
        [p for p in (blasted / "morphology").glob("*.png")])  # frames, history, the maps and the void's figures
    assert res["console_errors"] == [] and res["movie"] == "plays"
    assert res["images_ok"] == f"{n}/{n}"
    assert res["ok"]


def test_the_page_and_the_maps_refuse_a_file_the_run_did_not_write(run, capsys):
    from tuyere.report.run_page import write_page

    (run / "report.html").write_text("my notes")
    with pytest.raises(CaseError, match="report.html: a file this run did not write"):
        write_page(run)
    with pytest.raises(SystemExit) as exc:
        main(["view", str(run), "--rebuild", "--no-browser"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and "report.html" in err
    assert (run / "report.html").read_text() == "my notes"
    (run / "fields" / "speed.png").write_bytes(b"mine")
    with pytest.raises(SystemExit) as exc:
        main(["fields", str(run)])
    assert exc.value.code == 2 and "speed.png" in capsys.readouterr().err
    assert (run / "fields" / "speed.png").read_bytes() == b"mine"


def test_fields_at_one_time_and_view_without_a_browser(run, capsys, monkeypatch):
    (run / "report.html").unlink()
    main(["fields", str(run), "--time", "0.04"])
    out = capsys.readouterr().out
    assert f"picture: {run / 'fields' / 'speed.png'}" in out
    meta = _json(run / "fields" / "fields.json")
    assert meta["time_s"] == pytest.approx(0.04) and meta["window_s"] is None and meta["snapshots"] == 1

    def no_browser(*a, **k):
        raise webbrowser.Error("could not locate runnable browser")

    monkeypatch.setattr(webbrowser, "get", no_browser)
    main(["view", str(run)])  # no page yet: it is written first
    assert capsys.readouterr().out == f"page: {run / 'report.html'} (no browser opened: open it in one)\n"
    assert "the gas snapshot at t = 0.040 s" in (run / "report.html").read_text()


def test_view_of_a_folder_that_is_not_a_run_is_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["view", str(tmp_path), "--no-browser"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err == f"error: {tmp_path}: not a tuyere run folder (no summary.json)\n"
