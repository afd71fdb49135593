"""One page per run: ``RUN/report.html`` (`write_page`; ``tuyere view RUN`` opens it).

Self-contained as the sweep report is (`tuyere.report.html`: inline CSS, images as base64, the movie
as a base64 ``data:`` video, no external resource). It holds the run's void at P > 50 % with its 95 %
intervals, its stability and the raceway-closure check (`tuyere.demo.raceway_closure`, summary.json's
``closure``); the movie; the gas fields (`tuyere.fieldmaps`); the bed's history (`tuyere.history`); the
morphology's figures; links to the run's files and its ParaView export; the case file; and what made
the run (tuyere's version and commit, the machine: summary.json's ``provenance``).

A small script records in ``<body data-movie="...">`` whether the movie played (``plays``), failed
(``error``, also logged as a console error) or is absent (``none``), which
`tuyere.report.browser.check_page` reads back beside the images' count.
"""

from __future__ import annotations

import base64
import json
from datetime import datetime
from pathlib import Path

from tuyere.errors import CaseError
from tuyere.io import rundir
from tuyere.io.export import VTK_DIR
from tuyere.io.rundir import RunDir
from tuyere.report import html as H

MOVIE_SCRIPT = """
(function () {
  var v = document.querySelector('video'), b = document.body;
  if (!v) { b.setAttribute('data-movie', 'none'); return; }
  b.setAttribute('data-movie', 'loading');
  v.addEventListener('error', function () {
    b.setAttribute('data-movie', 'error'); console.error('tuyere report: the movie did not decode');
  });
  v.addEventListener('timeupdate', function () {
    if (v.currentTime > 0 && b.getAttribute('data-movie') !== 'error') { b.setAttribute('data-movie', 'plays'); }
  });
  var p = v.play();
  if (p && p.catch) { p.catch(function (e) { if (e && e.name !== 'NotAllowedError') {
    b.setAttribute('data-movie', 'error'); console.error('tuyere report: the movie did not play: ' + e); } }); }
})();
"""

#: the void's figures that the morphology writes, with their captions
MORPHOLOGY_FIGURES = {
    "probability.png": "P_pix,w: the share of the window's frames in which each pixel is in the void",
    "boundaries.png": "the void's boundary at each level over one frame of the window",
    "levels_grid.png": "the void at each level",
    "fluctuation.png": "the boundary's distance from the tip by direction over the frames",
}


def _num(x, unit: str = "", spec: str = ".1f") -> str:
    return H.fmt(None) if x is None else f"{format(x, spec)}{unit}"


def _interval(s: dict, key: str) -> str:
    ci = s.get(f"{key}_ci95")
    return H.fmt(None) if not ci or None in ci else f"[{ci[0]:.1f}, {ci[1]:.1f}]"


def _section_void(s: dict) -> str:
    if "void_frames" not in s and s.get("stage") == "done":
        return '<h2>The void</h2><p class="na">no void measured (morphology.measure = false)</p>'
    if "void_frames" not in s:
        return '<h2>The void</h2><p class="na">no morphology yet (the run has not finished its blast)</p>'
    rows = [[H.esc(name), _num(s.get(f"void_{key}_p50")), _interval(s, f"void_{key}")]
            for name, key in (("depth (mm)", "depth_mm"), ("height (mm)", "height_mm"), ("area (mm²)", "area_mm2"))]
    d, h = s.get("void_depth_mm_p50"), s.get("void_height_mm_p50")
    rows.append(["H/D", _num(h / d, "", ".2f") if d and h is not None else H.fmt(None), _interval(s, "void_h_over_d")])
    best = s.get("best_level")
    text = (f"<p>Over {s['void_frames']} frames of the morphology window. The best-matched level: "
            + (f"P &gt; {H.esc(best)} % (depth {_num(s.get('void_depth_mm'))} mm, height "
               f"{_num(s.get('void_height_mm'))} mm, mean IoU {_num(s.get('void_mean_iou'), '', '.3f')})"
               if best is not None else "none (no frame shows a void at the tip)")
            + f". Stable from {_num(s.get('void_stable_from_s'), ' s', '.3g')} (the earliest window start that "
            "gives the same void); integrated autocorrelation time "
            f"{_num(s.get('void_autocorrelation_frames'), ' frames', '.2f')}.</p>")
    warnings = "".join(f'<p class="warn">{H.esc(w)}</p>' for w in s.get("void_warnings") or [])
    return ("<h2>The void</h2>"
            + H.table(["P > 50 %", "value", "95 % interval (frames' sampling and the method's own error)"],
                      rows, left=1)
            + text + warnings + _closure(s.get("closure")))


def _closure(c: dict | None) -> str:
    if not c:
        return '<p class="na">Closure check: not run.</p>'
    mm = lambda v: H.fmt(None) if v is None else f"{1000 * v:.0f} mm"
    verdict = ('<b class="ok">a closed raceway</b>' if c["closed"] else
               '<b class="warn">not a closed raceway</b>: ' + H.esc("; ".join(c["failed"])))
    return (f"<p>Closure check (the void at P &gt; {c['level']:g} % under an intact bed surface, "
            f"<code>tuyere.demo.raceway_closure</code>): {verdict}. The void's top lies {mm(c.get('cover_m'))} "
            f"under the surface; the surface rose {mm(c['surface_rise_m'])} (the void's own volume: "
            f"{mm(c['void_rise_m'])}) and moved {mm(c['surface_drift_m'])} over the window.</p>")


def _section_movie(run: RunDir, s: dict) -> str:
    rec = s.get("movie") or {}
    path = run.path / Path(rec.get("path", "")).name if rec else None
    if path is None or not path.is_file():
        return ('<h2>The blast as a movie</h2><p class="na">no movie (<code>tuyere movie '
                f"{H.esc(run.path)}</code> renders it)</p>")
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    caption = (f"{rec.get('frames')} frames at {rec.get('fps')} per second, one per stored snapshot: the particles "
               "coloured by speed, the gas velocity as arrows, and from the morphology window on the void's "
               "P &gt; 50 % boundary dashed.")
    if rec.get("container") == "gif":
        body = f'<figure><img alt="the blast" src="data:image/gif;base64,{data}"><figcaption>{caption}</figcaption></figure>'
    else:
        body = (f'<figure><video controls muted loop playsinline preload="auto" style="max-width:100%" '
                f'src="data:video/mp4;base64,{data}"></video><figcaption>{caption}</figcaption></figure>')
    return "<h2>The blast as a movie</h2>" + body


def _section_fields(run: RunDir) -> str:
    meta_path = run.fields_dir / "fields.json"
    if not meta_path.is_file():
        return ('<h2>The gas</h2><p class="na">no field maps (<code>tuyere fields '
                f"{H.esc(run.path)}</code> draws them)</p>")
    meta = rundir.read_json(meta_path)
    when = (f"the mean of {meta['snapshots']} gas snapshots over {meta['window_s'][0]:.4g}-{meta['window_s'][1]:.4g} s"
            if meta.get("window_s") else f"the gas snapshot at t = {meta['time_s']:.3f} s")
    figs = [H.image(run.fields_dir / m["file"], m["name"],
                    f"{m['label']} ({m['units']}), {m['min']:.4g} to {m['max']:.4g}" if m["min"] is not None
                    else f"{m['label']} ({m['units']})") for m in meta["maps"]]
    return (f"<h2>The gas</h2><p>Seen along z ({H.esc(meta['projection'])}), {H.esc(when)}; the tuyere in grey, "
            "the void's P &gt; 50 % boundary in white.</p>"
            '<div style="display:grid;grid-template-columns:1fr 1fr;gap:0 1em">' + "".join(figs) + "</div>")


def _section_history(run: RunDir) -> str:
    return ("<h2>The bed's history</h2>"
            + H.image(run.history, "history", "the bed pressure drop with the bed's weight per area, the void's "
                      "area and depth in each frame, the particles' kinetic energy; the morphology window shaded, "
                      "the void's stable start dotted"))


def _section_morphology(run: RunDir) -> str:
    out = [H.image(run / "frames.png", "frames", "six frames of the blast, evenly spaced in time")]
    out += [H.image(run.morphology_dir / name, name, caption) for name, caption in MORPHOLOGY_FIGURES.items()
            if (run.morphology_dir / name).is_file()]
    return "<h2>The void's figures</h2>" + "".join(out)


def _section_files(run: RunDir) -> str:
    files = [(rundir.SUMMARY, "the run's figures"), (rundir.CASE, "the resolved case"), (rundir.LOG, "the log"),
             (f"{rundir.MORPHOLOGY_DIR}/morphology.json", "the void at every level"),
             (rundir.HISTORY_DATA, "the histories' data"), (f"{rundir.FIELDS_DIR}/fields.npz", "the field maps' arrays"),
             (f"{VTK_DIR}/particles.pvd", "ParaView: the particles"), (f"{VTK_DIR}/gas.pvd", "ParaView: the gas")]
    items = []
    for name, what in files:
        if (run / name).is_file():
            items.append(f'<li><a href="{H.esc(name)}">{H.esc(name)}</a>: {H.esc(what)}</li>')
    vtk = "" if (run / VTK_DIR / "particles.pvd").is_file() else (
        f"<p>No ParaView files yet: <code>tuyere export vtk {H.esc(run.path)}</code> writes them into "
        "<code>vtk/</code> beside this page.</p>")
    return "<h2>Files</h2><ul>" + "".join(items) + "</ul>" + vtk


def _section_provenance(s: dict) -> str:
    from tuyere.report import machine, versions

    p = s.get("provenance") or {}
    rows = [["tuyere", H.esc(p.get("tuyere", "not recorded"))],
            ["commit", H.esc(p.get("commit") or "not recorded (not a git checkout)")],
            ["machine", H.esc(json.dumps(p["machine"])) if p.get("machine") else H.fmt(None)],
            ["host", H.esc(p.get("host", ""))],
            ["wall time (s)", H.fmt(s.get("wall_time_s"))], ["blast wall time (s)", H.fmt(s.get("blast_wall_time_s"))],
            ["simulated (s)", H.fmt(s.get("simulated_s"))], ["particles", H.fmt(s.get("particles"))]]
    return ("<h2>What made this run</h2>" + H.table(["", "value"], rows, left=2)
            + "<p>This page was written by:</p>"
            + H.table(["", "value"], [[H.esc(k), H.esc(v)] for k, v in {**versions(), **machine()}.items()], left=2))


def write_page(run_dir) -> Path:
    """``RUN/report.html`` from what the run folder holds; returns its path. `CaseError` for a folder that is
    not a run, or a report.html there that the run did not write (`RunDir.owns`)."""
    run = RunDir(run_dir)
    if not run.is_run():
        raise CaseError(f"{run_dir}: not a tuyere run folder (no summary.json)")
    if not run.owns(run.page):
        raise CaseError(f"{run.page}: a file this run did not write (summary.json's outputs do not name it); "
                        "move it away first")
    s = run.summary()
    case_text = run.case_file.read_text() if run.case_file.is_file() else ""
    name = s.get("case", run.path.name)
    blast = s.get("blast_velocity_m_s")
    sections = [
        f"<h1>tuyere run: {H.esc(name)}</h1>",
        f"<p><code>{H.esc(run.path.resolve())}</code>, stage <b>{H.esc(s.get('stage'))}</b>"
        + (f", blast {H.fmt(blast)} m/s" if blast is not None else "")
        + f", {H.fmt(s.get('particles'))} particles, {H.fmt(s.get('simulated_s'))} s simulated. Page written "
        f"{H.esc(datetime.now().isoformat(timespec='seconds'))}.</p>",
        _section_void(s), _section_movie(run, s), _section_fields(run), _section_history(run),
        _section_morphology(run), _section_files(run),
        "<h2>Case file</h2>" + (f"<pre>{H.esc(case_text)}</pre>" if case_text else '<p class="na">no case.toml</p>'),
        _section_provenance(s),
        f"<script>{MOVIE_SCRIPT}</script>",
    ]
    rundir.write_text_atomic(run.page, H.page(f"tuyere run: {name}", sections))
    run.record_outputs([run.page])
    return run.page
