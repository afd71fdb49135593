"""The ``tuyere`` command: one program, subcommands.

Every `TuyereError` becomes one line ``error: ...`` on standard error and its
exit code (2 for bad input, 3 for a failed run); Ctrl-C exits with 130. A bug
(any other exception) is one line too, exit 1; ``TUYERE_TRACEBACK=1`` shows
its traceback.
"""

from __future__ import annotations

import os
import sys
import warnings

import click

from tuyere import ENVIRONMENT_ERRORS, ENVIRONMENT_WARNINGS, __version__
from tuyere.errors import CaseError, SimulationError, TuyereError, TuyereWarning


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="tuyere")
def cli():
    """CFD-DEM of the raceway a gas blast blows into a packed bed, and the
    probabilistic method that measures the void from many frames."""


@cli.group()
def bench():
    """Speed benchmarks; each prints one JSON object with --json."""


def _register():
    from tuyere.cli import cases, run

    for cmd in (cases.cases, cases.check, cases.similarity, cases.repose, cases.calibrate, run.run, run.demo, run.export):
        cli.add_command(cmd)
    from tuyere.cli import gas

    bench.add_command(gas.bench_cfd)
    bench.add_command(run.bench_dem)
    bench.add_command(run.bench_coupled)
    from tuyere.cli import morph

    cli.add_command(morph.morph)
    bench.add_command(morph.bench_morph)
    from tuyere.cli import sweep

    cli.add_command(sweep.sweep)
    from tuyere.cli import shapes

    cli.add_command(shapes.shapes)
    from tuyere.cli import movie

    cli.add_command(movie.movie)
    bench.add_command(movie.bench_movie)
    from tuyere.cli import page

    cli.add_command(page.fields)
    cli.add_command(page.view)


_register()


def _show_warning(message, category, filename, lineno, file=None, line=None, _default=warnings.showwarning):
    if issubclass(category, TuyereWarning):
        click.echo(f"warning: {message}", err=True)
    else:
        _default(message, category, filename, lineno, file, line)


def main(argv=None) -> None:
    warnings.showwarning = _show_warning
    for warning in ENVIRONMENT_WARNINGS:
        click.echo(f"warning: {warning}", err=True)
    try:
        if ENVIRONMENT_ERRORS:
            raise CaseError(ENVIRONMENT_ERRORS[0])
        cli.main(args=argv, prog_name="tuyere", standalone_mode=False)
    except TuyereError as err:
        click.echo(f"error: {err}", err=True)
        sys.exit(err.exit_code)
    except click.exceptions.Abort:
        click.echo("interrupted", err=True)
        sys.exit(130)
    except click.ClickException as err:
        err.show()
        sys.exit(err.exit_code)
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        sys.exit(130)
    except OSError as err:  # a file the code did not expect to fail: still one line
        click.echo(f"error: {err.filename or ''}: {err.strerror or err}", err=True)
        sys.exit(SimulationError.exit_code)
    except Exception as err:  # a bug: one line for the user, the traceback on request
        if os.environ.get("TUYERE_TRACEBACK"):
            raise
        first = (str(err).splitlines() or [""])[0]
        click.echo(f"error: internal error ({type(err).__name__}: {first}); please report it with the "
                   "traceback that TUYERE_TRACEBACK=1 prints", err=True)
        sys.exit(1)
