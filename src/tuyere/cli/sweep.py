"""``tuyere sweep``: one settled bed, one coupled case per blast velocity, a report."""

from __future__ import annotations

import json
from pathlib import Path

import click

from tuyere import runner
from tuyere.case import load_case
from tuyere.cli.options import force_option, json_option, quiet_option, set_option
from tuyere.errors import CaseError, SimulationError


def _printer(quiet: bool):
    if quiet:
        return None

    def show(ev: dict) -> None:
        kind = ev["event"]
        v = ev.get("velocity")
        tag = f"{v:g} m/s" if v is not None else ev.get("run", "")
        if kind == "settle-start":
            click.echo(f"settling the bed into {ev['path']}", err=True)
        elif kind == "settle-done":
            click.echo(f"settled in {ev['wall_time_s']:.1f} s", err=True)
        elif kind == "settle-skip":
            click.echo(f"settled bed: {ev['path']} (reused)", err=True)
        elif kind == "case-skip":
            click.echo(f"{tag}: done already ({ev['run_dir']})", err=True)
        elif kind == "case-start":
            click.echo(f"{tag}: {'resuming' if ev.get('resume') else 'started'} ({ev['run_dir']})", err=True)
        elif kind == "case-done":
            s = ev.get("summary", {})
            plateaus = s.get("plateaus") if v is None else None
            size = "" if plateaus else _size(s)
            click.echo(f"{tag}: {s.get('stage', 'finished')} in {ev['wall_time_s']:.1f} s{size}", err=True)
            for p in plateaus or ():
                click.echo(f"  {p.get('velocity_m_s', float('nan')):g} m/s {p.get('direction', '')}{_size(p)}", err=True)
        elif kind == "case-failed":
            click.echo(f"{tag}: failed: {ev['error']}", err=True)

    return show


def _size(s: dict) -> str:
    """", depth D mm, height H mm" at P > 50 % (else the best level) of a summary or plateau, or ""."""
    d, h = s.get("void_depth_mm_p50", s.get("void_depth_mm")), s.get("void_height_mm_p50", s.get("void_height_mm"))
    return f", depth {d:.0f} mm, height {h:.0f} mm" if isinstance(d, (int, float)) and isinstance(h, (int, float)) else ""


@click.command()
@click.argument("case", required=False)
@click.option("--velocities", metavar="V1,V2,...", help="Blast velocities at the tuyere tip, m/s (default: the case's blast.sweep).")
@click.option("--out", type=click.Path(file_okay=False), help="Sweep folder (re-use it to resume a killed sweep).")
@click.option("--scheduler", metavar="tcp://HOST:PORT", help="An existing Dask scheduler (default: a local cluster).")
@click.option("--connect-timeout", type=float, default=10.0, show_default=True, metavar="SECONDS",
              help="How long to wait for --scheduler to answer.")
@click.option("--workers", type=int, help="Worker processes of the local cluster (default: one a core, at most one a case).")
@click.option("--threads", type=int, help="Numba threads per case (default: cores / workers on the local cluster, "
              "a worker machine's cores / its worker's --nthreads on --scheduler; at most NUMBA_NUM_THREADS).")
@click.option("--hysteresis", is_flag=True, help="One run instead: up through the velocities, then back down (the top "
              "once), each plateau time.end long, the void measured on each; the report draws the loop.")
@click.option("--report", "report_dir", type=click.Path(file_okay=False), help="Only (re)build the table, figures and report.html of this sweep folder.")
@click.option("--cold-model", "cold_run", type=click.Path(file_okay=False), metavar="RUN_DIR",
              help="With --report: a finished cold-model run whose void the report sets beside the experiment's.")
@set_option
@force_option
@quiet_option
@json_option
def sweep(case, velocities, out, scheduler, connect_timeout, workers, threads, hysteresis, report_dir, cold_run,
          overrides, force, quiet, as_json):
    """Run CASE at several blast velocities from one settled bed, in parallel on Dask.

    Writes one run folder a velocity (v168/, v184/, ...), table.csv,
    table.parquet, figures/ and a self-contained report.html. With
    --hysteresis, one run (hysteresis/) of the up-and-down schedule instead,
    its table one row a plateau. With --scheduler the workers must see the
    --out folder by the same path.
    """
    from tuyere.report import build_report
    from tuyere.sweep import check_scheduler_address, check_velocities, parse_velocities, run_sweep

    if report_dir:
        if case or out or velocities or scheduler or hysteresis:
            raise CaseError("--report DIR takes no CASE, --out, --velocities, --scheduler or --hysteresis")
        files = build_report(report_dir, cold_run=cold_run)
        if as_json:
            click.echo(json.dumps({"sweep_dir": str(report_dir), "files": [str(f) for f in files]}))
        else:
            for f in files:
                click.echo(str(f))
        return
    if cold_run:
        raise CaseError("--cold-model RUN_DIR goes with --report DIR")
    if not case:
        raise CaseError("CASE missing: a preset name (tuyere cases) or a .toml file expected (or --report DIR)")
    if not out:
        raise CaseError("--out DIR missing: the sweep folder")
    c = load_case(case, overrides, force=force)
    vs = parse_velocities(velocities) if velocities is not None else check_velocities(c.blast.sweep)
    if not connect_timeout > 0:
        raise CaseError(f"--connect-timeout {connect_timeout:g}: a positive number of seconds expected")
    if scheduler is not None:
        check_scheduler_address(scheduler)
    result = run_sweep(c, vs, out, run_one=runner.blast_case, settle_one=runner.settle_one, scheduler=scheduler,
                       n_workers=workers, threads=threads, progress=_printer(quiet or as_json),
                       hysteresis=hysteresis, connect_timeout=connect_timeout)
    if as_json:
        from tuyere.report import collect_rows

        rows, _ = collect_rows(Path(out))
        click.echo(json.dumps({**result.to_dict(), "table": [{k: v for k, v in r.items() if not k.startswith("_")}
                                                             for r in rows]}, default=str))
    else:
        for f in result.files:
            click.echo(str(f))
        click.echo(f"sweep: {len(result.cases) - len(result.failed)} of {len(result.cases)} cases done in "
                   f"{result.wall_time_s:.1f} s; report: {Path(out) / 'report.html'}")
    if result.failed:
        raise SimulationError(f"{len(result.failed)} of {len(result.cases)} cases did not finish ("
                              + "; ".join(f"{k}: {result.cases[k].get('error', result.cases[k].get('status'))}"
                                          for k in result.failed)
                              + "); re-run the same command to retry them")
