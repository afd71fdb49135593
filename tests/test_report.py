"""The sweep report: one self-contained HTML file with the table, the paper's values, the
correlations, the Froude table, the case file and the versions; it renders in headless Chromium."""

from __future__ import annotations

import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from tuyere.case import load_case
from tuyere.cli import main
from tuyere.io import rundir
from tuyere.report import build_report, collect_rows
from tuyere.report.browser import check_page, find_chromium
from tuyere.report.paper import paper_value

#: our (made-up, test-only) voids: velocity -> (depth at P>50 %, height at P>50 %), mm
OURS = {168.0: (210.0, 190.0), 200.0: (470.0, 520.0), 232.0: (800.0, 1000.0)}


def _png(path: Path, text: str) -> None:
    fig, ax = plt.subplots(figsize=(2, 2), dpi=50)
    ax.text(0.5, 0.5, text, ha="center")
    fig.savefig(path)
    plt.close(fig)


@pytest.fixture
def sweep_dir(tmp_path) -> Path:
    """A partial paper-slot sweep written by hand: three runs done, 216 m/s not started."""
    out = tmp_path / "sweep"
    out.mkdir()
    case = load_case("paper-slot")
    rundir.write_text_atomic(out / "case.toml", case.to_toml())
    cases = {}
    for v, (d, h) in OURS.items():
        run = out / f"v{v:g}"
        (run / "morphology").mkdir(parents=True)
        rundir.write_json_atomic(run / "summary.json", {
            "stage": "done", "particles": 29000, "blast_velocity_m_s": v, "wall_time_s": 1234.5,
            "void_depth_mm": 1.05 * d, "void_height_mm": 1.05 * h, "void_area_mm2": 3.0e5, "best_level": 40,
            "void_depth_mm_p50": d, "void_height_mm_p50": h})
        _png(run / "morphology" / "boundaries.png", f"{v:g}")
        _png(run / "morphology" / "probability.png", f"P {v:g}")
        cases[run.name] = {"velocity_m_s": v, "run_dir": run.name, "status": "done", "task_wall_time_s": 1240.0}
    cases["v216"] = {"velocity_m_s": 216.0, "run_dir": "v216", "status": "pending"}
    rundir.write_json_atomic(out / "sweep.json", {"case": "paper-slot", "cases": cases, "wall_time_s": 4000.0,
                                                  "settle": {"done": True, "wall_time_s": 321.0},
                                                  "scheduler": "LocalCluster (2 processes)"})
    (out / "settled").mkdir()
    rundir.write_json_atomic(out / "settled" / "summary.json", {
        "particles": 29000, "bed_height_m": 3.538, "solid_fraction_bulk": 0.602, "mean_coordination": 4.7,
        "settle_sim_time_s": 1.15})
    return out


def test_rows_read_summaries_and_the_paper(sweep_dir):
    rows, manifest = collect_rows(sweep_dir)
    assert [r["velocity_m_s"] for r in rows] == [168.0, 200.0, 216.0, 232.0]
    by_v = {r["velocity_m_s"]: r for r in rows}
    r = by_v[232.0]
    assert (r["void_depth_mm_p50"], r["void_height_mm_p50"]) == (800.0, 1000.0)
    assert (r["paper_depth_mm"], r["paper_height_mm"]) == (830.0, 962.5)
    assert r["depth_vs_paper_pct"] == pytest.approx(100 * (800 / 830 - 1))
    assert r["height_vs_paper_pct"] == pytest.approx(100 * (1000 / 962.5 - 1))
    assert r["h_over_d_p50"] == pytest.approx(1.25)
    assert r["void_depth_mm_best"] == pytest.approx(840.0)
    assert by_v[216.0]["status"] == "pending" and by_v[216.0]["void_depth_mm_p50"] is None
    assert by_v[216.0]["paper_depth_mm"] is None  # plume-like: the paper gives no number
    assert by_v[168.0]["paper_depth_mm"] == 200.0 and by_v[168.0]["_paper_approx"] is True


def test_morphology_json_fills_what_the_summary_lacks(tmp_path):
    run = tmp_path / "v200"
    (run / "morphology").mkdir(parents=True)
    rundir.write_json_atomic(run / "summary.json", {"stage": "done"})
    rundir.write_json_atomic(run / "morphology" / "morphology.json", {
        "best_level": 60, "levels": {"50.0": {"depth_mm": 400.0, "height_mm": 500.0, "area_mm2": 1.5e5},
                                     "60": {"depth_mm": 380.0, "height_mm": 470.0, "area_mm2": 1.4e5}}})
    from tuyere.report.table import row_for_run

    r = row_for_run(run, 200.0, case_name="paper-slot")
    assert (r["void_depth_mm_p50"], r["void_height_mm_p50"], r["void_area_mm2_p50"]) == (400.0, 500.0, 1.5e5)
    assert (r["best_level"], r["void_depth_mm_best"], r["void_area_mm2"]) == (60.0, 380.0, 1.4e5)
    assert r["depth_vs_paper_pct"] == pytest.approx(100 * (400 / 450 - 1))


def test_paper_values_match_the_paper_text():
    text = (Path(__file__).parents[2] / "shared" / "paper.txt")
    if text.is_file():
        body = text.read_text()
        assert "962.5 mm and 830.0 mm" in body and "105.1 mm" in body and "200-mm diameter" in body
    assert paper_value("paper-slot", 232)["depth_mm"] == 830.0
    assert paper_value("paper-slot", 232)["height_mm"] == 962.5
    assert paper_value("cold-model", 56.6) == {**paper_value("cold-model", 56.6), "depth_mm": 105.1, "height_mm": 120.0}
    assert paper_value("paper-slot", 190) is None and paper_value("tiny", 80) is None


def test_report_is_self_contained_and_holds_the_values(sweep_dir):
    files = build_report(sweep_dir)
    html = (sweep_dir / "report.html").read_text()
    assert sweep_dir / "report.html" in files and (sweep_dir / "table.parquet").is_file()
    # nothing for the browser to fetch: no http(s) or protocol-relative src/href/url()/@import
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", html, re.I)
    assert not re.search(r"url\(\s*['\"]?\s*(https?:)?//", html, re.I) and "@import" not in html
    assert "<link" not in html and "<iframe" not in html
    assert html.count('src="data:image/png;base64,') == 3  # depth/height, voids, probability maps
    # the table values, ours and the paper's
    for d, h in OURS.values():
        assert f">{d:.4g}<" in html and f">{h:.4g}<" in html
    assert ">830<" in html and ">962.5<" in html and ">-3.6<" in html.replace("+", "")
    assert "Cases done: <b>3 of 4</b>" in html and "partial sweep" in html
    # correlations, similarity, case file, versions, machine, wall times
    assert "D_R / D_T = 0.315 * RF**0.587" in html and "not evaluated" in html
    assert "U/U_mf" in html and "height 3.538 m" in html and "solid fraction 0.602" in html
    assert "Fr_s" in html and "20 m3/h" in html and "16 m3/h" in html and "56.6 m/s" in html
    assert "[blast]" in html and "velocity = 232.0" in html
    for dist in ("tuyere", "numpy", "dask", "distributed", "pyarrow", "matplotlib"):
        assert f"<td class=\"l\">{dist}</td>" in html
    assert "1234" in html and "LocalCluster (2 processes)" in html and "321" in html
    assert "DOI 10.3390/en13164041" in html


def test_report_of_an_empty_sweep_without_morphology_figures(tmp_path):
    out = tmp_path / "s"
    run = out / "v40"
    run.mkdir(parents=True)
    rundir.write_json_atomic(run / "summary.json", {"stage": "blasting"})
    rundir.write_text_atomic(out / "case.toml", load_case("tiny").to_toml())
    build_report(out)
    html = (out / "report.html").read_text()
    assert "voids side by side: not available" in html and "probability maps: not available" in html
    assert html.count("data:image/png;base64,") == 1


def _cold_run(tmp_path, depth_mm: float, height_mm: float, name: str = "cold") -> Path:
    """A finished cold-model run folder written by hand: summary.json and case.toml."""
    run = tmp_path / name
    run.mkdir()
    rundir.write_text_atomic(run / "case.toml", load_case("cold-model").to_toml())
    drops = [[0.5, 900.0], [0.7, 1800.0], [0.9, 1900.0], [1.1, 2000.0], [1.2, 1850.0]]  # window 0.7-1.2 s
    rundir.write_json_atomic(run / "summary.json", {
        "case": "cold-model", "stage": "done", "blast_velocity_m_s": 56.6, "particles": 43000,
        "bed_height_m": 0.387, "solid_fraction_bulk": 0.56, "blast_wall_time_s": 2633.0, "void_frames": 50,
        "bed_pressure_drop_pa": drops, "best_level": 50,
        "void_depth_mm_p50": depth_mm, "void_height_mm_p50": height_mm,
        "void_depth_mm": depth_mm, "void_height_mm": height_mm})
    return run


def test_cold_model_run_beside_the_experiment(sweep_dir, tmp_path):
    rec_run = _cold_run(tmp_path, 100.0, 114.0)
    files = build_report(sweep_dir, cold_run=rec_run)
    rec = json.loads((sweep_dir / "cold-model.json").read_text())
    assert sweep_dir / "cold-model.json" in files
    assert rec["h_over_d_p50"] == pytest.approx(1.14)
    assert (rec["paper_depth_mm"], rec["paper_height_mm"]) == (105.1, 120.0)
    assert rec["bed_pressure_drop_median_pa"] == pytest.approx(1875.0)  # median of 1800, 1900, 2000, 1850
    rho = load_case("cold-model").particles.density
    assert rec["bed_weight_per_area_pa"] == pytest.approx(rho * 0.56 * 9.81 * 0.387)
    html = (sweep_dir / "report.html").read_text()
    section = html[html.index("Cold model (paper Appendix B)"):]
    assert ">1.14<" in section and ">1.16<" in section and ">105.1<" in section and ">962.5<" in section
    assert "paper-slot, ours (this sweep)" in section and ">1.25<" in section  # our 232 m/s: 1000 / 800
    assert "no H/D" not in section
    build_report(sweep_dir)  # a rebuild keeps the attached run
    assert "cold-model, ours" in (sweep_dir / "report.html").read_text()


def test_cold_model_without_a_void_says_so(sweep_dir, tmp_path):
    build_report(sweep_dir, cold_run=_cold_run(tmp_path, 0.0, 0.0))
    html = (sweep_dir / "report.html").read_text()
    assert "Our cold model has no void at P &gt; 50 %, so no H/D" in html


def test_report_without_a_cold_model_run_says_how_to_attach_one(sweep_dir):
    build_report(sweep_dir)
    assert "No cold-model run attached" in (sweep_dir / "report.html").read_text()


@pytest.mark.parametrize("which", ["paper-slot run", "unfinished", "missing"])
def test_cli_cold_model_bad_run(sweep_dir, tmp_path, capsys, which):
    run = _cold_run(tmp_path, 10.0, 10.0)
    if which == "paper-slot run":
        s = json.loads((run / "summary.json").read_text())
        rundir.write_json_atomic(run / "summary.json", {**s, "case": "paper-slot"})
    elif which == "unfinished":
        s = json.loads((run / "summary.json").read_text())
        rundir.write_json_atomic(run / "summary.json", {**s, "stage": "blasting"})
    else:
        run = tmp_path / "nothing-here"
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "--report", str(sweep_dir), "--cold-model", str(run)])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and f"--cold-model {run}" in err
    assert not (sweep_dir / "cold-model.json").exists()


def test_cli_cold_model_needs_report(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "tiny", "--out", str(tmp_path / "s"), "--cold-model", str(tmp_path)])
    assert exc.value.code == 2 and "--cold-model RUN_DIR goes with --report DIR" in capsys.readouterr().err


def test_cli_report(sweep_dir, capsys):
    main(["sweep", "--report", str(sweep_dir), "--json"])
    res = json.loads(capsys.readouterr().out)
    assert str(sweep_dir / "report.html") in res["files"]


@pytest.mark.parametrize("args", [["sweep", "--report", "/nonexistent/sweep"], ["sweep", "tiny", "--report", "/tmp"]])
def test_cli_report_bad_input(args, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(args)
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.startswith("error: ") and err.count("\n") == 1


def test_cli_report_of_a_folder_that_is_no_sweep(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["sweep", "--report", str(tmp_path)])
    assert exc.value.code == 2 and "not a sweep folder" in capsys.readouterr().err


def test_the_report_links_the_page_of_each_run_that_has_one(sweep_dir):
    (sweep_dir / "v200" / "report.html").write_text("<html></html>")
    build_report(sweep_dir)
    text = (sweep_dir / "report.html").read_text()
    assert '<a href="v200/report.html">v200</a>' in text and 'href="v168/report.html"' not in text


@pytest.mark.skipif(find_chromium() is None, reason="chromium not installed (apt-get install -y chromium)")
def test_report_renders_in_headless_chromium(sweep_dir, tmp_path):
    build_report(sweep_dir)
    res = check_page(sweep_dir / "report.html", tmp_path / "shot.png", window=(1280, 1800))
    assert res["console_errors"] == []
    assert res["images_ok"] == "3/3"  # the page's own check: every embedded PNG decoded
    assert res["nonblank"] and res["png_stats"]["std"] > 0.05
    assert res["png_stats"]["shape"] == [1800, 1280]
    assert "tuyere sweep report: paper-slot" in res["dom"] and ">962.5<" in res["dom"]
    assert res["ok"]


@pytest.mark.skipif(find_chromium() is None, reason="chromium not installed (apt-get install -y chromium)")
def test_chromium_check_catches_a_broken_image(tmp_path):
    """The check is not vacuous: a page with an undecodable image and a script error fails it."""
    page = tmp_path / "bad.html"
    page.write_text('<!DOCTYPE html><html><body><h1>x</h1><img alt="broken" src="data:image/png;base64,AAAA">'
                    "<script>window.addEventListener('load', function () {"
                    "var i = document.images[0]; document.body.setAttribute('data-images-ok',"
                    " (i.naturalWidth > 0 ? 1 : 0) + '/1'); undefinedFunction(); });</script></body></html>")
    res = check_page(page, tmp_path / "bad.png", window=(400, 300))
    assert not res["ok"]
    assert res["images_ok"] == "0/1"
    assert any("undefinedFunction" in e or "Uncaught" in e for e in res["console_errors"])


def test_probability_maps_drawn_from_npz(sweep_dir):
    """With probability.npz the maps are drawn from the counts (one colour scale), not copied PNGs."""
    run = sweep_dir / "v200"
    yy, xx = np.mgrid[0:100, 0:150]
    counts = ((xx - 10) ** 2 + (yy - 50) ** 2 < 30 ** 2).astype(np.int32) * 8
    np.savez_compressed(run / "morphology" / "probability.npz", counts=counts, n_frames=8,
                        tip=np.array([10.0, 50.0]), mm_per_px=4.0)
    from tuyere.report.figures import probability_figure

    rows, _ = collect_rows(sweep_dir)
    path = probability_figure(rows, sweep_dir, sweep_dir / "p.png")
    img = plt.imread(path)
    assert path.is_file() and img.shape[1] > 300  # one panel: only v200 has the counts


def test_intervals_reach_the_table_the_page_and_the_figure(sweep_dir):
    """The P > 50 % void's 95 % intervals of a run's summary: two table columns each, beside the value."""
    run = sweep_dir / "v232"
    s = json.loads((run / "summary.json").read_text())
    s.update(void_depth_mm_ci95=[760.0, 845.0], void_height_mm_ci95=[930.0, 1080.0],
             void_area_mm2_ci95=[2.5e5, 3.2e5], void_h_over_d_ci95=[1.1, 1.4],
             void_depth_mm_ci95_sampling=[770.0, 835.0], void_depth_mm_ci95_method=[790.0, 806.0],
             void_autocorrelation_frames=2.5, void_stable_from_s=1.6)
    rundir.write_json_atomic(run / "summary.json", s)
    rows, _ = collect_rows(sweep_dir)
    r = {row["velocity_m_s"]: row for row in rows}[232.0]
    assert (r["void_depth_mm_ci95_low"], r["void_depth_mm_ci95_high"]) == (760.0, 845.0)
    assert (r["void_h_over_d_ci95_low"], r["void_h_over_d_ci95_high"]) == (1.1, 1.4)
    assert r["void_autocorrelation_frames"] == 2.5 and r["void_stable_from_s"] == 1.6
    # the combined interval's parts, each under its own columns
    assert (r["void_depth_mm_ci95_sampling_low"], r["void_depth_mm_ci95_sampling_high"]) == (770.0, 835.0)
    assert (r["void_depth_mm_ci95_method_low"], r["void_depth_mm_ci95_method_high"]) == (790.0, 806.0)
    assert r["void_height_mm_ci95_sampling_low"] is None
    assert {row["velocity_m_s"]: row for row in rows}[168.0]["void_depth_mm_ci95_low"] is None
    build_report(sweep_dir)
    header = (sweep_dir / "table.csv").read_text().splitlines()[0].split(",")
    assert {"void_depth_mm_ci95_low", "void_depth_mm_ci95_high", "void_stable_from_s",
            "void_depth_mm_ci95_sampling_low", "void_h_over_d_ci95_method_high"} <= set(header)
    html = (sweep_dir / "report.html").read_text()
    assert "void_depth_mm_ci95_sampling_low</th>" not in html      # the parts stay in table.csv
    assert ">800 [760, 845]<" in html and ">1000 [930, 1080]<" in html
