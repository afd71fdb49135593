"""``tuyere cases`` and ``tuyere check``."""

from __future__ import annotations

import json
import math

import click

from tuyere.case import check_case, load_case, preset_names, read_case_dict
from tuyere.cli.options import force_option, json_option, set_option
from tuyere.errors import CaseError
from tuyere.similarity import similarity_report


@click.group(invoke_without_command=True)
@click.pass_context
def cases(ctx):
    """List the built-in cases; `tuyere cases show NAME` prints one as TOML."""
    if ctx.invoked_subcommand is None:
        for name in preset_names():
            data, _ = read_case_dict(name)
            click.echo(f"{name:12s} {data.get('description', '')}")


@cases.command("show")
@click.argument("name")
@set_option
def show(name, overrides):
    """Print case NAME (a preset or a file) as TOML you can copy and edit."""
    click.echo(load_case(name, overrides, force=True).to_toml(), nl=False)


@click.command()
@click.argument("case")
@set_option
@force_option
@json_option
def check(case, overrides, force, as_json):
    """Validate CASE (a preset name or a .toml file) without running it: its keys, its particles
    and its gas grid (the tuyere's cells and inlet, `GasGrid.from_case`)."""
    from tuyere.gas import GasGrid
    from tuyere.particles.shapes import check_particles

    c = load_case(case, overrides, force=force)
    GasGrid.from_case(c)
    warnings = check_case(c, force=True) + check_particles(c, force=force)
    info = {
        "case": c.name,
        "valid": True,
        "particles": c.particles.count,
        "cells": list(c.gas.cells),
        "rayleigh_step_s": c.rayleigh_step(),
        "dem_step_fraction_of_rayleigh": c.dem.step / c.rayleigh_step(),
        "warnings": warnings,
    }
    if as_json:
        click.echo(json.dumps(info))
    else:
        click.echo(f"{case}: valid ({c.particles.count} particles, DEM step "
                   f"{c.dem.step:g} s = {info['dem_step_fraction_of_rayleigh']:.0%} of Rayleigh)")
        for w in warnings:
            click.echo(f"warning: {w}")


@click.command()
@click.argument("case_a")
@click.argument("case_b")
@click.option("--solid-fraction", type=click.FloatRange(0, 1, min_open=True, max_open=True), default=0.6,
              show_default=True, help="The beds' solid fraction phi (Fr_g and U_mf).")
@json_option
def similarity(case_a, case_b, solid_fraction, as_json):
    """Froude numbers Fr_s, Fr_g of CASE_A and CASE_B, the blast that makes B similar
    to A, and how near each bed is to fluidising (U/U_mf)."""
    rep = similarity_report(load_case(case_a, force=True), load_case(case_b, force=True),
                            solid_fraction=solid_fraction)
    if as_json:
        click.echo(json.dumps(rep))
        return
    for key in ("a", "b"):
        f = rep[key]
        click.echo(f"{f['case']:12s} u = {f['blast_velocity_m_s']:.4g} m/s  Q = {f['flow_rate_m3_h']:.4g} m3/h  "
                   f"d = {f['particle_diameter_m']:.4g} m  Fr_s = {f['Fr_s']:.4g}  Fr_g = {f['Fr_g']:.4g}")
        click.echo(f"{'':12s} over the slot U = {f['superficial_velocity_m_s']:.3g} m/s, "
                   f"U_mf (Ergun, phi = {f['solid_fraction']:g}) = {f['minimum_fluidisation_velocity_m_s']:.3g} m/s, "
                   f"U/U_mf = {f['U_over_U_mf']:.3g}")
    click.echo(f"{rep['b']['case']} is similar to {rep['a']['case']} at u = {rep['b_similar_velocity_m_s']:.4g} m/s "
               f"(Q = {rep['b_similar_flow_rate_m3_h']:.4g} m3/h)")


@click.command()
@click.argument("case")
@set_option
@click.option("--rolling-friction", "rolling", default=None, metavar="LIST",
              help="Comma-separated contact.rolling_friction values to scan (default: the case's).")
@click.option("--free", is_flag=True, help="A free heap in a periodic slab, also for a case with front and back walls.")
@json_option
def repose(case, overrides, rolling, free, as_json):
    """The angle of repose of CASE's spheres: a column collapsed into a heap (tuyere.particles.repose),
    in CASE's own slot when it has front and back walls, else in a periodic slab; to set
    contact.rolling_friction against a measured angle. About a minute a value for ~2 500 spheres."""
    from tuyere.particles.repose import angle_of_repose

    base = load_case(case, list(overrides), force=True)
    values = [base.contact.rolling_friction] if rolling is None else _floats(rolling, "--rolling-friction")
    for mur in values:
        c = load_case(case, [*overrides, f"contact.rolling_friction={mur}"], force=True)
        rep = {"case": c.name, "friction_particle": c.contact.friction_particle, "rolling_friction": mur,
               **angle_of_repose(c, walled=False if free else None)}
        if as_json:
            click.echo(json.dumps(rep))
        else:
            where = "free heap" if free or not c.walls.front_back else f"in the {c.domain.thickness * 1e3:g} mm slot"
            click.echo(f"{c.name}: mu_s = {c.contact.friction_particle:g}, mu_r = {mur:g}, {where}: angle of repose "
                       f"{rep['angle_deg']:.1f} +- {rep['angle_stderr_deg']:.1f} deg ({rep['particles']} spheres, "
                       f"{rep['wall_time_s']:.0f} s)")


def _floats(text: str, option: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise CaseError(f"{option}: comma-separated numbers expected, got {text!r}") from None
    if not all(math.isfinite(v) and v >= 0 for v in values):
        raise CaseError(f"{option}: finite values >= 0 expected, got {text!r}")
    return values


@click.command()
@click.argument("case")
@set_option
@click.option("--angle", required=True, type=float, help="The measured angle of repose, deg.")
@click.option("--fraction", type=float, default=None, help="A measured bulk solid fraction, compared with the model's.")
@click.option("--values", default=None, metavar="LIST", help="Comma-separated trial values of the fitted key "
              "(particles.aspect of clumps, contact.rolling_friction of spheres); default five over its range.")
@click.option("--seeds", default=3, show_default=True, type=click.IntRange(min=2), help="Beds per trial value.")
@click.option("--bond", type=float, default=None, help="Set the cohesion first, at this Bond number F_c / (m g).")
@click.option("--cohesion", default="jkr", show_default=True, help="The cohesion law of --bond.")
@click.option("--out", "out_file", required=True, type=click.Path(dir_okay=False),
              help="The calibrated case, as TOML (a new file).")
@json_option
def calibrate(case, overrides, angle, fraction, values, seeds, bond, cohesion, out_file, as_json):
    """Fit CASE's clump aspect (no rolling friction), or its spheres' rolling friction, to a measured angle of
    repose, over several beds (tuyere.particles.calibrate); write the calibrated case. Minutes a trial for
    ~2 500 particles: the default 5 values x 3 beds is about an hour on two cores."""
    from pathlib import Path

    from tuyere.io.rundir import write_text_atomic
    from tuyere.particles.calibrate import calibrate as run

    path = Path(out_file)
    if path.exists():
        raise CaseError(f"--out {path}: exists; a new file expected (nothing was overwritten)")
    base = load_case(case, list(overrides), force=True)
    trial_values = None if values is None else _floats(values, "--values")

    def show(t):
        if not as_json:
            click.echo(f"  {t.value:g} (bed {t.seed}): {t.angle_deg:.1f} +- {t.angle_stderr_deg:.1f} deg, solid fraction "
                       f"{t.solid_fraction:.3f}, {t.particles} particles, {t.wall_time_s:.0f} s", err=True)

    rep = run(base, angle=angle, values=trial_values, seeds=seeds, fraction=fraction, bond=bond, cohesion=cohesion,
              progress=show)
    fitted = rep.pop("case")
    header = (f"# calibrated by tuyere calibrate from {case}: {rep['key']} = {rep['value']:.4g} +- "
              f"{rep['value_stderr']:.2g} for an angle of repose of {angle:g} deg ({seeds} beds a value)\n")
    write_text_atomic(path, header + fitted.to_toml())
    rep["out"] = str(path)
    if as_json:
        click.echo(json.dumps(rep))
        return
    for v, m, s, phi in rep["means"]:
        click.echo(f"{rep['key']} = {v:g}: {m:.1f} +- {s:.1f} deg (mean of {seeds} beds), solid fraction {phi:.3f}")
    click.echo(f"{rep['key']} = {rep['value']:.4g} +- {rep['value_stderr']:.2g} gives {angle:g} deg; "
               f"the beds settle at a solid fraction of {rep['solid_fraction_model']:.3f}")
    for w in rep["warnings"]:
        click.echo(f"warning: {w}")
    click.echo(f"written: {path}")
