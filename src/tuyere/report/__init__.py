"""The sweep report: table (CSV, Parquet), figures and one self-contained HTML file.

``build_report(sweep_dir)`` reads a finished or partial sweep directory (see
`tuyere.sweep`) and writes ``table.csv``, ``table.parquet``,
``figures/*.png`` and ``report.html`` into it. The HTML embeds the figures as
base64 PNG and holds the table with the paper's values beside ours, the
empirical correlations (`tuyere.correlations`), the Froude similarity of
paper-slot and cold-model (`tuyere.similarity`), a `cold-model` run's void
beside the experiment's when one is attached (``cold_run``, kept in the
sweep folder as ``cold-model.json``), the case file, the versions of tuyere
and its main dependencies, the machine and the wall times. A hysteresis
sweep's report draws the loop instead of the curves and sets each velocity's
up and down branches side by side (`loop_pairs`).
"""

from __future__ import annotations

import platform
import tomllib
from datetime import datetime
from importlib import metadata
from pathlib import Path
from statistics import median

from tuyere import __version__
from tuyere.machine import machine_info
from tuyere.io import rundir
from tuyere.io.rundir import RunDir, SweepDir
from tuyere.report import html as H
from tuyere.report.figures import write_figures
from tuyere.report.paper import PAPER_CITATION, PAPER_VALUES
from tuyere.report.table import collect_rows, loop_pairs, row_for_run, table_columns, write_table

__all__ = ["build_report", "cold_model_record", "collect_rows", "write_table", "versions", "machine"]

#: distributions whose versions the report lists
MAIN_DEPENDENCIES = ("numpy", "numba", "scipy", "pyamg", "pydantic", "h5py", "scikit-image", "matplotlib",
                     "dask", "distributed", "pyarrow", "click")
#: the paper's acceptance band for each velocity's void (issue 6)
ACCEPT_PCT = 25.0
#: the attached cold-model run's record, in the sweep folder
COLD_FILE = "cold-model.json"


def versions() -> dict:
    out = {"tuyere": __version__, "python": platform.python_version()}
    for dist in MAIN_DEPENDENCIES:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = None
    return out


def machine() -> dict:
    info = dict(machine_info())
    info["platform"] = platform.platform()
    info["node"] = platform.node()
    return info


def _load_case(sweep_dir: Path):
    from tuyere.case import case_from_dict

    path = SweepDir(sweep_dir).case_file
    if not path.is_file():
        return None, ""
    text = path.read_text()
    try:
        return case_from_dict(tomllib.loads(text), str(path)), text
    except Exception:  # noqa: BLE001 - a case that no longer loads is shown as text, not a failed report
        return None, text


def _monotonic(rows: list[dict], key: str) -> str:
    pts = [(r["velocity_m_s"], r[key]) for r in rows if r.get(key) is not None]
    if len(pts) < 2:
        return "not enough data"
    ys = [y for _, y in sorted(pts)]
    return "yes" if all(b >= a for a, b in zip(ys, ys[1:])) else "no"


#: table columns shown with the P > 50 % void's 95 % interval beside the value
WITH_INTERVAL = {"void_depth_mm_p50": "void_depth_mm_ci95", "void_height_mm_p50": "void_height_mm_ci95",
                 "void_area_mm2_p50": "void_area_mm2_ci95", "h_over_d_p50": "void_h_over_d_ci95"}


def _section_table(rows: list[dict], hysteresis: bool = False) -> str:
    # the combined interval is shown beside its value; its two parts stay in table.csv
    folded = {f"{k}{part}_{end}" for k in WITH_INTERVAL.values() for part in ("", "_sampling", "_method")
              for end in ("low", "high")}
    shown = [c for c in table_columns(rows) if c[0] not in ("run_dir",) and c[0] not in folded]
    body = []
    for r in rows:
        cells = []
        for name, kind, _ in shown:
            v = r.get(name)
            ci = WITH_INTERVAL.get(name)
            if ci and v is not None and r.get(f"{ci}_low") is not None and r.get(f"{ci}_high") is not None:
                cells.append(f"{H.fmt(v)} [{H.fmt(r[f'{ci}_low'])}, {H.fmt(r[f'{ci}_high'])}]")
            elif name.endswith("_pct") and v is not None:
                cls = "ok" if abs(v) <= ACCEPT_PCT else "warn"
                cells.append(f'<span class="{cls}">{v:+.1f}</span>')
            elif name == "status":
                cells.append(H.esc(v or ""))
            else:
                cells.append(H.fmt(v))
        body.append(cells)
    legend = "".join(f"<li><code>{H.esc(n)}</code>: {H.esc(d)}</li>" for n, _, d in shown)
    legend += ("<li>[low, high] beside a P &gt; 50 % value: its 95 % interval, the frames' sampling (a block "
               "bootstrap over the frames) and the method's own error (threshold, colour weights, pixels) combined "
               "(columns <code>..._ci95_low</code>, <code>..._ci95_high</code> of table.csv; each part alone in "
               "<code>..._ci95_sampling_...</code> and <code>..._ci95_method_...</code>)</li>")
    notes = "".join(f"<li>{r['velocity_m_s']:g} m/s: {H.esc(r['_paper_note'])}</li>"
                    for r in rows if r.get("_paper_note"))
    return ("<h2>Table: ours beside the paper's</h2>"
            + H.table([n for n, _, _ in shown], body, left=0)
            + (f"<p>The paper's values ({H.esc(PAPER_CITATION)}):</p><ul>{notes}</ul>" if notes else
               "<p class=\"na\">The paper reports no values for this case.</p>")
            + f"<details><summary>Columns</summary><ul>{legend}</ul></details>"
            + (_loop_text(rows) if hysteresis else
               f"<p>Trend with velocity: depth at P &gt; 50 % monotonic: <b>{_monotonic(rows, 'void_depth_mm_p50')}</b>; "
               f"height at P &gt; 50 % monotonic: <b>{_monotonic(rows, 'void_height_mm_p50')}</b>. "
               f"Deviations within &plusmn;{ACCEPT_PCT:g} % of the paper are green.</p>"))


def _loop_text(rows: list[dict]) -> str:
    """The loop in numbers: each velocity blown on both branches, down against up at P > 50 %."""
    pairs = loop_pairs(rows)
    if not pairs:
        return '<p class="na">No velocity measured on both branches yet.</p>'
    body = [[H.fmt(p["velocity_m_s"]), H.fmt(p["depth_up_mm"]), H.fmt(p["depth_down_mm"]),
             H.fmt(p["depth_down_minus_up_mm"]), H.fmt(p["height_up_mm"]), H.fmt(p["height_down_mm"]),
             H.fmt(p["height_down_minus_up_mm"])] for p in pairs]
    return ("<h3>The loop: each velocity on the way up and on the way down (P &gt; 50 %)</h3>"
            + H.table(["u (m/s)", "depth up (mm)", "depth down (mm)", "down - up", "height up (mm)",
                       "height down (mm)", "down - up"], body)
            + "<p>The literature's raceway is larger on the decreasing branch (Flint &amp; Burgess 1992; "
              "Sarkar, Gupta et al., Metall. Mater. Trans. B 2003; Rajneesh, Sarkar &amp; Gupta, ISIJ Int. 44 "
              "(2004) 1298): down - up &gt; 0. The figure's error bars are the 95 % intervals where the "
              "morphology gives them.</p>")


def _section_correlations(case, rows) -> tuple[str, list]:
    from tuyere.correlations import CASE_MAPPING, evaluate

    if case is None:
        return "<h2>Empirical correlations</h2><p class=\"na\">No case.toml in the sweep folder.</p>", []
    vs = sorted({r["velocity_m_s"] for r in rows}) or [case.blast.velocity]
    evals = evaluate(case, vs)
    parts = ["<h2>Empirical correlations</h2>"]
    for c in evals:
        if c["values_mm"]:
            vals = ", ".join(f"{v:g} m/s: {m:.4g} mm" for v, m in c["values_mm"].items())
        else:
            vals = f'<span class="na">not evaluated: {H.esc(c["reason"])}</span>'
        extra = ""
        if c.get("source"):
            extra += f"<li>formula read in: {H.esc(c['source'])}</li>"
        if c.get("notes") and c["values_mm"]:
            extra += f"<li>notes: {H.esc(c['notes'])}</li>"
        if c.get("group"):
            ratio = c.get("group_ratio") or {}
            gs = ", ".join(f"{v:g} m/s: {g:.3g}" + (f" ({ratio[v]:.3g}x)" if v in ratio else "")
                           for v, g in c["group"].items())
            ref = c.get("group_reference")
            extra += (f"<li>group <code>{H.esc(c['group_formula'])}</code>: {gs}"
                      + (f" &mdash; in brackets, its ratio to {ref:.3g}, its value at the source's own operating point"
                         if ref else "")
                      + "</li>")
        parts.append(f"<h3>{H.esc(c['key'])} ({H.esc(c['quantity'])})</h3><ul>"
                     f"<li>formula: <code>{H.esc(c['formula'])}</code> ({H.esc(c['units'])})</li>"
                     f"<li>source: {H.esc(c['citation'])}</li><li>validity: {H.esc(c['validity'])}</li>"
                     f"{extra}<li>values: {vals}</li></ul>")
    parts.append('<p class="note">Correlations whose formulas could not be read in a source are not evaluated '
                 "(Hatano et al., Flint &amp; Burgess, Gupta &amp; Rudolph, Sastry et al., Mondal et al. among "
                 "them); see docs/validation.md.</p>")
    mapping = [[f"<code>{H.esc(k)}</code>", H.esc(v)] for k, v in CASE_MAPPING.items()]
    parts.append("<details><summary>Which case keys feed the correlations</summary>"
                 + H.table(["input", "from the case"], mapping, left=2) + "</details>")
    return "".join(parts), evals


def _section_similarity() -> str:
    from tuyere.case import load_case
    from tuyere.similarity import fluidisation, froude_numbers, similarity_report

    try:
        a, b = load_case("paper-slot", force=True), load_case("cold-model", force=True)
    except Exception as err:  # noqa: BLE001 - the report says why the section is missing
        return f"<h2>Froude similarity</h2><p class=\"na\">not available ({H.esc(err)})</p>"
    rep = similarity_report(a, b)
    rows = []
    for key in ("a", "b"):
        f = rep[key]
        rows.append([H.esc(f["case"]), H.fmt(f["blast_velocity_m_s"]), H.fmt(f["flow_rate_m3_h"]),
                     H.fmt(1000 * f["particle_diameter_m"]), H.fmt(f["Fr_s"]), H.fmt(f["Fr_g"]), H.fmt(f["U_over_U_mf"])])
    for q in (16.0, 20.0):
        u = q / 3600.0 / b.tuyere.area
        bq = b.for_velocity(u)
        f = froude_numbers(bq)
        rows.append([f"cold-model at {q:g} m3/h", H.fmt(u), H.fmt(q), H.fmt(1000 * f["particle_diameter_m"]),
                     H.fmt(f["Fr_s"]), H.fmt(f["Fr_g"]), H.fmt(fluidisation(bq)["U_over_U_mf"])])
    return ("<h2>Froude similarity (paper Section 2.2)</h2>"
            + H.table(["case", "u (m/s)", "Q (m3/h)", "d_p (mm)", "Fr_s", "Fr_g", "U/U_mf"], rows)
            + "<p>U/U_mf: the blast spread over the slot's cross-section against Ergun's minimum fluidisation "
              "velocity of a bed at solid fraction 0.6 (<code>tuyere similarity</code>).</p>"
            + f"<p>cold-model is similar (equal Fr_s) to paper-slot at u = {rep['b_similar_velocity_m_s']:.4g} m/s, "
              f"Q = {rep['b_similar_flow_rate_m3_h']:.4g} m3/h through the {1e6 * b.tuyere.area:.3g} mm² tip.</p>"
            + '<p class="note">The paper is not consistent about the cold flow rate: its text (Section 2.2) says '
              "20 m3/h, its Table A2 says 16 m3/h. Our cold-model preset uses 16 m3/h = 56.6 m/s through an "
              "8.86 mm square tip (10:1 of the 88.6 mm paper-slot tip).</p>")


def cold_model_record(run_dir) -> dict:
    """The void of a finished ``cold-model`` run with its bed and blast figures, for the report.

    The void is the run's table row (`row_for_run`: P > 50 % and best level,
    H/D, the experiment's values beside); added are the analysis window (s),
    the frames, the bed height (m) and solid fraction, the blast's wall time
    (s), the median bed pressure drop over the window (Pa) and the bed's
    weight per area ρ_p φ g H (Pa).
    """
    from tuyere.case import load_case
    from tuyere.errors import CaseError
    from tuyere.history import bed_weight_per_area

    run_dir = Path(run_dir)
    run = RunDir(run_dir)
    s = run.summary()
    if s.get("case") != "cold-model" or s.get("stage") != "done" or not run.case_file.is_file():
        raise CaseError(f"--cold-model {run_dir}: a finished run of the cold-model case expected "
                        f"(case.toml, and summary.json with case 'cold-model' and stage 'done')")
    case = load_case(run.case_file, force=True)
    t0, t1 = case.morphology.window
    drops = [dp for t, dp in s.get("bed_pressure_drop_pa", []) if t0 <= t <= t1]
    row = {k: v for k, v in row_for_run(run_dir, s["blast_velocity_m_s"], case_name="cold-model").items()
           if not k.startswith("_")}
    phi, height = s.get("solid_fraction_bulk"), s.get("bed_height_m")
    return {**row, "source": str(run_dir.resolve()), "window_s": [t0, t1], "frames": s.get("void_frames"),
            "bed_height_m": height, "solid_fraction_bulk": phi, "blast_wall_time_s": s.get("blast_wall_time_s"),
            "bed_pressure_drop_median_pa": float(median(drops)) if drops else None,
            "bed_weight_per_area_pa": bed_weight_per_area(case.particles.density, phi, height)}


def _section_cold_model(sweep_dir: Path, rows: list[dict]) -> str:
    head = "<h2>Cold model (paper Appendix B)</h2>"
    rec = rundir.read_json(sweep_dir / COLD_FILE)
    if not rec:
        return head + ('<p class="na">No cold-model run attached: <code>tuyere run cold-model --out RUN</code>, '
                       "then <code>tuyere sweep --report DIR --cold-model RUN</code>.</p>")
    exp = PAPER_VALUES["cold-model"][56.6]
    sim = PAPER_VALUES["paper-slot"][232.0]
    table = [["cold-model, ours", H.fmt(rec["velocity_m_s"]), H.fmt(rec["void_depth_mm_p50"]),
              H.fmt(rec["void_height_mm_p50"]), H.fmt(rec["h_over_d_p50"])],
             ["cold-model, the experiment", "56.6", H.fmt(exp["depth_mm"]), H.fmt(exp["height_mm"]),
              H.fmt(exp["height_mm"] / exp["depth_mm"], ".3g")],
             ["paper-slot, the paper's simulation", "232", H.fmt(sim["depth_mm"]), H.fmt(sim["height_mm"]),
              H.fmt(sim["height_mm"] / sim["depth_mm"], ".3g")]]
    ours232 = [r for r in rows if abs(r["velocity_m_s"] - 232.0) < 0.05 and r["status"] == "done"]
    if ours232:
        r = ours232[0]
        table.append(["paper-slot, ours (this sweep)", "232", H.fmt(r["void_depth_mm_p50"]),
                      H.fmt(r["void_height_mm_p50"]), H.fmt(r["h_over_d_p50"])])
    no_void = not rec.get("void_depth_mm_p50")
    drop, weight = rec.get("bed_pressure_drop_median_pa"), rec.get("bed_weight_per_area_pa")
    return (head + H.table(["", "u (m/s)", "depth P>50 % (mm)", "height P>50 % (mm)", "H/D"], table)
            + ("<p><b>Our cold model has no void at P &gt; 50 %, so no H/D</b> to set beside the experiment's.</p>"
               if no_void else "")
            + f"<p>The run: <code>{H.esc(rec.get('source'))}</code>, window {H.esc(rec.get('window_s'))} s, "
              f"{H.fmt(rec.get('frames'))} frames; best level {H.fmt(rec.get('best_level'))} % "
              f"({H.fmt(rec.get('void_depth_mm_best'))} &times; {H.fmt(rec.get('void_height_mm_best'))} mm); "
              f"bed {H.fmt(rec.get('bed_height_m'))} m at solid fraction {H.fmt(rec.get('solid_fraction_bulk'))}; "
              f"median bed pressure drop over the window {H.fmt(drop)} Pa against the bed's weight per area "
              f"{H.fmt(weight)} Pa; blast wall time {H.fmt(rec.get('blast_wall_time_s'))} s.</p>")


def _settled_bed_line(sweep_dir: Path) -> str:
    """The settled bed's figures from ``settled/summary.json`` (empty when absent)."""
    bed = SweepDir(sweep_dir).settle_run.summary()
    if "bed_height_m" not in bed:
        return ""
    return (f"<p>Settled bed: {H.fmt(bed.get('particles'))} particles, height {H.fmt(bed.get('bed_height_m'))} m, "
            f"bulk solid fraction {H.fmt(bed.get('solid_fraction_bulk'))}, mean coordination "
            f"{H.fmt(bed.get('mean_coordination'))}, {H.fmt(bed.get('settle_sim_time_s'))} s simulated.</p>")


def _section_runs(rows, manifest, sweep_dir: Path) -> str:
    body, runs = [], {}
    for r in rows:  # a hysteresis sweep's plateaus are one run
        runs.setdefault(r["run_dir"], []).append(r)
    for r, *more in runs.values():
        entry = manifest.get("cases", {}).get(r["run_dir"], {})
        velocity = H.fmt(r["velocity_m_s"]) if not more else H.esc(" → ".join(f"{x['velocity_m_s']:g}" for x in [r, *more]))
        page = sweep_dir / r["run_dir"] / rundir.PAGE
        link = (f'<a href="{H.esc(r["run_dir"])}/{rundir.PAGE}">{H.esc(r["run_dir"])}</a>' if page.is_file()
                else H.esc(r["run_dir"]))
        body.append([link, velocity, H.esc(entry.get("status") or r["status"] or ""),
                     H.fmt(r.get("wall_time_s") if not more else (entry.get("summary") or {}).get("wall_time_s")),
                     H.fmt(entry.get("task_wall_time_s")),
                     H.esc(entry.get("host", "")), H.esc(entry.get("error", ""))])
    settle = manifest.get("settle", {})
    return ("<h2>Runs and wall times</h2><p>Each run's name links its own page (its movie, gas fields and "
            "histories) where it has one.</p>"
            + H.table(["run", "u (m/s)", "status", "run wall (s)", "task wall (s)", "host", "error"], body, left=1)
            + f"<p>Settling: {H.fmt(settle.get('wall_time_s'))} s wall; sweep: {H.fmt(manifest.get('wall_time_s'))} s "
              f"wall in total (all invocations); scheduler: {H.esc(manifest.get('scheduler', 'n/a'))}.</p>"
            + _settled_bed_line(sweep_dir))


def _kv(d: dict) -> str:
    return H.table(["key", "value"], [[H.esc(k), H.esc("" if v is None else v)] for k, v in d.items()], left=2)


def build_report(sweep_dir, *, cold_run=None) -> list[Path]:
    """Write table.csv, table.parquet, figures/*.png and report.html for ``sweep_dir``; returns the paths.

    ``cold_run``: a finished ``cold-model`` run folder whose void the report
    sets beside the experiment's; its record is kept in the sweep folder
    (``cold-model.json``), so later rebuilds show it without the argument.
    """
    from tuyere.errors import CaseError

    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise CaseError(f"--report {sweep_dir}: no such sweep folder")
    rows, manifest = collect_rows(sweep_dir)
    if not rows and not manifest:
        raise CaseError(f"--report {sweep_dir}: not a sweep folder (no sweep.json and no v*/ run folders)")
    cold = []
    if cold_run is not None:
        rundir.write_json_atomic(sweep_dir / COLD_FILE, cold_model_record(cold_run))
        cold = [sweep_dir / COLD_FILE]
    case, case_text = _load_case(sweep_dir)
    case_name = manifest.get("case") or (case.name if case else sweep_dir.name)
    hysteresis = bool(manifest.get("hysteresis"))
    written = cold + write_table(rows, sweep_dir)
    corr_html, evals = _section_correlations(case, rows)
    title = f"{case_name}: " + ("the hysteresis loop, the void on each plateau in the order blown" if hysteresis
                                else "void size against blast velocity")
    figs = write_figures(rows, sweep_dir, correlations=evals, title=title, case_name=case_name, hysteresis=hysteresis)
    written += [p for p in figs.values() if p is not None]
    n_done = sum(1 for r in rows if r["status"] == "done")
    sections = [
        f"<h1>tuyere sweep report: {H.esc(case_name)}</h1>",
        f"<p>Generated {H.esc(datetime.now().isoformat(timespec='seconds'))} by tuyere {H.esc(__version__)} from "
        f"<code>{H.esc(sweep_dir.resolve())}</code>. Cases done: <b>{n_done} of {len(rows)}</b>"
        + (" &mdash; a partial sweep: re-run the same <code>tuyere sweep</code> command to finish it." if n_done < len(rows) else ".")
        + "</p>",
        _section_table(rows, hysteresis),
        "<h2>Figures</h2>",
        H.image(figs["loop"], "the hysteresis loop",
                "void depth and height on each plateau against its velocity, in the order blown: the up branch and "
                "the down branch in two colours, P > 50 % filled, the best level hollow, 95 % intervals as error "
                "bars where the morphology gives them") if hysteresis else
        H.image(figs["depth_height"], "depth and height against velocity",
                "void depth and height against blast velocity: ours at P > 50 % and at the best level, the paper's "
                "(stars; ≈ marks the paper's approximate values), correlations where evaluable"),
        H.image(figs["voids"], "voids side by side", "the voids side by side, as the paper's Fig. 6"),
        H.image(figs["probability_maps"], "probability maps", "P_pix,w maps on one colour scale"),
        corr_html,
        _section_similarity(),
        _section_cold_model(sweep_dir, rows),
        _section_runs(rows, manifest, sweep_dir),
        "<h2>Case file</h2>" + (f"<pre>{H.esc(case_text)}</pre>" if case_text else '<p class="na">no case.toml</p>')
        + ("<p>The one run blows <code>blast.schedule</code> = "
           + H.esc(manifest.get("cases", {}).get(SweepDir.HYSTERESIS, {}).get("schedule"))
           + " ([velocity m/s, duration s]: up through <code>blast.sweep</code> and back down, each plateau "
             "<code>time.end</code> long); every other key is as above.</p>" if hysteresis else
           "<p>Each run sets <code>blast.velocity</code> to its velocity; every other key is as above.</p>"),
        "<h2>Versions</h2>" + _kv(versions()),
        "<h2>Machine</h2>" + _kv(machine()),
        f"<h2>Reference</h2><p>{H.esc(PAPER_CITATION)}. Reported values used: "
        + H.esc("; ".join(f"{c}: " + ", ".join(f"{v:g} m/s" for v in vals) for c, vals in PAPER_VALUES.items()))
        + ".</p>",
    ]
    path = sweep_dir / "report.html"
    rundir.write_text_atomic(path, H.page(f"tuyere sweep: {case_name}", sections))
    written.append(path)
    _readable(written)
    return written


def _readable(paths) -> None:
    """The atomic writes leave 0600 files; a report is for sharing: 0644 less the umask."""
    import os

    mask = os.umask(0)
    os.umask(mask)
    for p in paths:
        try:
            Path(p).chmod(0o644 & ~mask)
        except OSError:
            pass
