"""``tuyere fields`` and ``tuyere view``: a run's gas fields as pictures, and its page in the browser."""

from __future__ import annotations

import click


@click.command()
@click.argument("run_dir", metavar="RUN", type=click.Path(file_okay=False))
@click.option("--time", "time_", type=float, default=None, metavar="S",
              help="The gas snapshot nearest this time (s) [the mean over the morphology window].")
@click.option("--z", "z", type=float, default=None, metavar="M",
              help="The cell layer holding this z (m) [the mean over the slot's thickness].")
def fields(run_dir, time_, z):
    """The gas fields of RUN as maps (void fraction, gas speed, pressure, k and nu_t, slip) with their colour
    bars, the tuyere and the void's P > 50 % boundary: RUN/fields/*.png, fields.npz and fields.json."""
    from tuyere.fieldmaps import write_fields
    from tuyere.io.rundir import RunDir
    from tuyere.movie import snapshots_of

    snapshots_of(run_dir)  # a run folder with snapshots, or one line saying why not
    written = write_fields(run_dir, time=time_, z=z)
    if RunDir(run_dir).page.is_file():  # the page shows the new maps
        from tuyere.report.run_page import write_page

        write_page(run_dir)
    for p in written:
        click.echo(f"{'picture' if p.suffix == '.png' else 'data'}: {p}")


@click.command()
@click.argument("run_dir", metavar="RUN", type=click.Path(file_okay=False))
@click.option("--rebuild", is_flag=True, help="Write RUN/report.html again from the folder as it is now.")
@click.option("--no-browser", is_flag=True, help="Only print the page's path.")
def view(run_dir, rebuild, no_browser):
    """Open RUN's page (RUN/report.html: the void, the movie, the gas fields, the histories, the case) in the
    browser, writing it first where it is missing; prints its path where no browser is present."""
    import webbrowser

    from tuyere.io.rundir import RunDir
    from tuyere.report.run_page import write_page

    run = RunDir(run_dir)
    page = write_page(run_dir) if rebuild or not run.page.is_file() else run.page
    opened = False
    if not no_browser:
        try:
            opened = webbrowser.get().open(page.resolve().as_uri())
        except webbrowser.Error:  # no browser on this machine
            opened = False
    click.echo(f"page: {page}" + ("" if opened else " (no browser opened: open it in one)"))
