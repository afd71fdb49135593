"""`tuyere demo`: its case, its framing, the raceway check and its closing lines."""

import json
import math

import numpy as np
import pytest

from tuyere.case import bed_volume_estimate, load_case
from tuyere.cli import main
from tuyere.cli.run import demo_lines
from tuyere.demo import (COVER_MIN_DIAMETERS, DRIFT_MAX_DIAMETERS, LIFT_MAX_DIAMETERS, LOOSE_SOLID_FRACTION,
                         SURFACE_MARGIN_DIAMETERS, demo_case, raceway_closure)
from tuyere.io.cache import settled_bed_key
from tuyere.morphology.render import View, tuyere_tip_pixel


def test_the_demo_is_tiny_blown_at_50_m_s_on_tiny_s_own_bed():
    tiny, demo = load_case("tiny"), demo_case()
    assert tiny.blast.velocity == 100.0 and tiny.time.end == 0.5  # tiny itself is unchanged
    assert demo.blast.velocity == 50.0 and demo.time.end == 1.0 and demo.morphology.window == (0.5, 1.0)
    # the same packing and settle: the demo takes tiny's cached bed
    assert settled_bed_key(demo) == settled_bed_key(tiny) and demo.name == tiny.name
    a, b = tiny.model_dump(), demo.model_dump()
    changed = {k for k in a if a[k] != b[k]}
    assert changed == {"blast", "time", "morphology"}
    assert {k for k in a["morphology"] if a["morphology"][k] != b["morphology"][k]} == {"window", "view", "image_size"}


@pytest.mark.parametrize("bed_height", [0.45, 0.5641, 0.62])
def test_the_demo_view_shows_the_settled_surface_with_a_margin(bed_height):
    tiny, case = load_case("tiny"), demo_case(bed_height)
    view, base = View.from_case(case), View.from_case(tiny)  # from_case refuses non-square pixels
    margin = SURFACE_MARGIN_DIAMETERS * case.particles.diameter
    assert view.y0 == 0.0 and bed_height + margin <= view.y1 < bed_height + margin + view.dy
    assert (view.x0, view.x1, view.width) == (base.x0, base.x1, base.width)
    assert view.mm_per_px == pytest.approx(base.mm_per_px) and view.dy == pytest.approx(view.dx)
    col, row = tuyere_tip_pixel(case, view)
    assert 0 <= col < view.width and 0 <= row < view.height


def test_before_the_settle_the_view_is_framed_for_the_loosest_bed():
    # the view of the case written before the bed is settled (seen by a run resumed from a killed settle)
    # shows any settled bed of solid fraction >= LOOSE_SOLID_FRACTION (random loose packing is ~0.55)
    case = demo_case()
    loosest = bed_volume_estimate(case, LOOSE_SOLID_FRACTION)
    assert case.morphology.view[3] >= loosest + SURFACE_MARGIN_DIAMETERS * case.particles.diameter
    assert loosest > bed_volume_estimate(case, 0.55)


# ------------------------------------------------------------ the raceway check on a bed of known shape

R_P = 0.01        # tiny's sphere radius, m
PITCH = 0.021     # lattice pitch, m
ROW = PITCH * math.sqrt(3) / 2   # spacing of its rows, m
HOLE = (0.15, 0.14, 0.08)   # centre x, y and radius of the void, m; the tuyere tip is at (0.0667, 0.1111)
ROWS = 22         # rows of the bed: centres up to 0.392 m


def _lattice(rows=ROWS):
    """One layer of spheres (centred in z) on a triangular lattice of PITCH, ``rows`` rows from the floor."""
    pts = []
    for j in range(rows):
        xs = np.arange(R_P + 0.5 * PITCH * (j % 2), 0.6 - R_P, PITCH)
        pts += [(x, R_P + j * ROW, 0.0443 / 2) for x in xs]
    return np.array(pts)


def _hole(bed, hx=HOLE[0], hy=HOLE[1], r=HOLE[2]):
    return bed[np.hypot(bed[:, 0] - hx, bed[:, 1] - hy) > r]


def _run(tmp_path, name, frames, view_top=0.6):
    """A run of the demo's case whose snapshots are ``frames`` (t = 0, then three over the window 0.5-1 s)."""
    from tuyere.io.snapshots import snapshot_path, write_particle_snapshot

    run = tmp_path / name
    run.mkdir()
    (run / "case.toml").write_text(demo_case(view_top - 0.1).to_toml())
    for i, (t, pos) in enumerate(zip([0.0, 0.5, 0.75, 1.0], frames)):
        write_particle_snapshot(snapshot_path(run, i), time=t, step=i, position=pos, velocity=np.zeros_like(pos),
                                radius=np.full(len(pos), R_P))
    return run


def test_raceway_closure_reads_a_closed_void_a_lifted_bed_and_a_chimney(tmp_path):
    bed = _lattice()
    hx, hy, r = HOLE

    closed = raceway_closure(_run(tmp_path, "closed", [bed] + [_hole(bed)] * 3))
    assert closed["closed"] and closed["failed"] == [] and closed["frames"] == 3
    # the open region of a hole of centres within r reaches to r - R_P from its centre, and less than r + R_P
    assert hy + r - R_P - 0.002 <= closed["void_top_m"] <= hy + r + R_P
    # the surface, the half point of the top row, neither rose nor moved (the void only lowers the bulk a little)
    assert abs(closed["surface_rise_m"]) < 0.002 and closed["surface_drift_m"] < 0.001
    assert closed["cover_m"] == pytest.approx(closed["surface_m"] - closed["void_top_m"])
    assert closed["cover_diameters"] >= COVER_MIN_DIAMETERS  # ~9 d: the top row at 0.392 m, the void's top ~0.22 m
    assert closed["void_rise_m"] == pytest.approx(closed["void_area_mm2"] * 1e-6 / 0.6)
    assert math.pi * (r - R_P) ** 2 * 0.9 <= closed["void_area_mm2"] * 1e-6 <= math.pi * (r + R_P) ** 2

    # four rows more over the same void: the surface rose 4 rows (73 mm), twice the void's own volume (~35 mm)
    lifted = raceway_closure(_run(tmp_path, "lifted", [bed] + [_hole(_lattice(ROWS + 4))] * 3))
    assert lifted["surface_rise_m"] == pytest.approx(4 * ROW, abs=0.002)
    assert lifted["lift_m"] == pytest.approx(4 * ROW - closed["void_rise_m"], abs=0.002)
    assert lifted["lift_diameters"] > LIFT_MAX_DIAMETERS and not lifted["closed"]
    assert any("the bed was lifted" in f for f in lifted["failed"])

    # still rising over the window, by 0, 1 and 2 rows: the halves' medians (the middle frame left out) differ by 2 rows
    rising = raceway_closure(_run(tmp_path, "rising", [bed] + [_hole(_lattice(ROWS + k)) for k in range(3)]))
    assert rising["surface_drift_m"] == pytest.approx(2 * ROW, abs=0.002)
    assert rising["drift_diameters"] > DRIFT_MAX_DIAMETERS and not rising["closed"]

    # a chimney from the tip to the surface: the void is open to the free board
    chimney = bed[~((bed[:, 0] < hx + r) & (bed[:, 1] > hy - r))]
    open_ = raceway_closure(_run(tmp_path, "open", [bed] + [chimney] * 3))
    assert not open_["closed"] and open_["void_top_m"] == pytest.approx(open_["view_top_m"])
    assert any("open to the free board" in f for f in open_["failed"])

    # a view that cuts the void
    cut = raceway_closure(_run(tmp_path, "cut", [bed] + [_hole(bed)] * 3, view_top=hy + r / 2))
    assert not cut["closed"] and any("cut by the view" in f for f in cut["failed"])


# ------------------------------------------------------------ the closing lines

CLOSED = {"closed": True, "failed": [], "level": 50.0, "window_s": [0.5, 1.0], "cover_m": 0.319,
          "cover_diameters": 15.95, "surface_rise_m": 0.0288, "void_rise_m": 0.0287, "surface_drift_m": 0.0016}


def test_the_closing_lines_print_the_void_with_its_interval_when_the_summary_has_one():
    summary = {"void_level_percent": 50, "void_depth_mm": 112.36, "void_height_mm": 193.125}
    plain = demo_lines(summary, CLOSED)
    assert plain[0] == "void at P > 50 % (best-matched level), 0.5-1 s: depth 112.4 mm, height 193.1 mm"
    assert plain[1].startswith("a closed raceway: its top lies 319 mm (15.9 particle diameters) under the bed surface")
    with_ci = demo_lines({**summary, "void_depth_mm_ci95": [104.04, 120.3], "void_height_mm_ci95": [180.0, 205.55]},
                         CLOSED)
    assert with_ci[0] == ("void at P > 50 % (best-matched level), 0.5-1 s: depth 112.4 mm [104.0, 120.3], "
                          "height 193.1 mm [180.0, 205.6] (95 % intervals: the frames' sampling and the method's own "
                          "error)")
    # an interval the bootstrap could not give is left out
    assert demo_lines({**summary, "void_depth_mm_ci95": None, "void_height_mm_ci95": None}, CLOSED) == plain
    failed = {**CLOSED, "closed": False, "failed": ["the bed was lifted", "the bed is not at rest"]}
    assert demo_lines(summary, failed)[1] == "not a closed raceway: the bed was lifted; the bed is not at rest"
    none = demo_lines({"void_level_percent": None, "void_depth_mm": 0.0, "void_height_mm": 0.0}, failed)
    assert none[0].startswith("void: none over 0.5-1 s")


# ------------------------------------------------------------ the demo itself

@pytest.mark.slow
def test_the_demo_blows_a_raceway_closed_under_an_intact_surface(tmp_path, capsys, monkeypatch):
    """The whole demo from an empty cache (~1-2 min): its void is a raceway under a surface at rest, in view."""
    monkeypatch.setenv("TUYERE_CACHE", str(tmp_path / "cache"))
    run = tmp_path / "demo"
    main(["demo", "--out", str(run), "--quiet"])
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads((run / "summary.json").read_text())
    c = raceway_closure(run)
    d = c["particle_diameter_m"]
    # the statistics of the demo's run (2026-12-17, one thread): cover 16.0 d, lift 0.0 d, drift 0.08 d;
    # at 55 m/s the bed lifts (lift 1.8 d, drift 0.8 d) and at tiny's 100 m/s it leaves the slot
    assert c["closed"], c["failed"]
    assert c["cover_diameters"] >= COVER_MIN_DIAMETERS and c["lift_diameters"] <= LIFT_MAX_DIAMETERS
    assert c["drift_diameters"] <= DRIFT_MAX_DIAMETERS
    # a raceway, not a pore: at least 5 d high (193 mm of the 564 mm bed on the run above)
    assert summary["void_height_mm_p50"] >= 5 * 1000 * d
    # the view shows the settled surface 5 d down and the blasted surface at least 2 d down
    assert c["view_top_m"] >= summary["bed_height_m"] + SURFACE_MARGIN_DIAMETERS * d
    assert c["view_top_m"] - c["surface_max_m"] >= 2 * d
    # it ends by naming the movie and the page, after the void and the closure
    assert lines[-2] == f"movie: {run / 'movie.mp4'}" and lines[-1].startswith(f"page: {run / 'report.html'}")
    assert summary["closure"]["closed"] == c["closed"] and summary["closure"]["cover_m"] == c["cover_m"]
    assert lines[-3].startswith("a closed raceway: its top lies")
    assert lines[-4].startswith("void at P > ") and " depth " in lines[-4]
    if summary.get("void_depth_mm_ci95"):
        assert "[" in lines[-4]
