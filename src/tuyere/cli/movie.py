"""``tuyere movie`` and ``tuyere bench movie``: the blast of a run folder as a movie."""

from __future__ import annotations

import os
import tempfile
import time

import click

from tuyere.cli.options import emit, json_option, set_option

workers_option = click.option("--workers", type=click.IntRange(min=1), default=None,
                              help="Processes rendering the frames [the usable cores, at most one per 64 frames].")
z_option = click.option("--z", "z", type=float, default=None, metavar="M",
                        help="The gas arrows on the cell layer holding this z (m) [averaged over the thickness].")


@click.command()
@click.argument("run_dir", metavar="RUN", type=click.Path(file_okay=False))
@click.option("--out", type=click.Path(dir_okay=False), default=None,
              help="Write the movie here (a new file) [RUN/movie.mp4, or RUN/movie.gif without ffmpeg].")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True, max=120), default=10, show_default=True,
              help="Frames per second (one frame a snapshot).")
@workers_option
@z_option
def movie(run_dir, out, fps, workers, z):
    """Every particle snapshot of RUN as one frame of a movie: the particles coloured by speed, the gas
    velocity as arrows, the time (MP4 through ffmpeg, else an animated GIF)."""
    from tuyere.movie import write_movie

    done = write_movie(run_dir, out=out, workers=workers, fps=fps, z=z)
    click.echo(f"movie: {done['path']} ({done['frames']} frames, rendered in {done['render_s']:.1f} s on "
               f"{done['workers']} workers)")


@click.command("movie")
@click.argument("run_dir", metavar="[RUN]", type=click.Path(file_okay=False), required=False)
@click.option("--case", "case_name", default=None,
              help="No RUN: time a stand-in run of this case instead (its settled bed blown for three frames, "
                   "then those repeated: tuyere.movie.stand_in_run).")
@click.option("--frames", type=click.IntRange(min=1), default=None,
              help="The stand-in's frame count [the case's time.end / time.frame_interval + 1].")
@set_option
@workers_option
@json_option
def bench_movie(run_dir, case_name, frames, overrides, workers, as_json):
    """Time the rendering of RUN's frames (no movie written; the frames go to a temporary folder), or of a
    stand-in run of --case (e.g. --case paper-slot: its 3.6 s blast's 181 frames).

    render_s is the wall time of every frame as PNG over the workers, encode_s that of the MP4 (or
    GIF) from them; the numba kernel and the imports are loaded before the clock starts.
    """
    from tuyere.case import load_case
    from tuyere.errors import CaseError
    from tuyere.io.rundir import RunDir
    from tuyere.machine import machine_info
    from tuyere.movie import default_workers, encode, encoder, render_frames, snapshots_of, speed_scale, stand_in_run

    if (run_dir is None) == (case_name is None):
        raise CaseError("bench movie: a RUN folder or --case NAME expected (one of them)")
    with tempfile.TemporaryDirectory(prefix="tuyere-bench-movie-") as tmp:
        if case_name is not None:
            c = load_case(case_name, overrides)
            n = frames or int(round(c.time.end / c.time.frame_interval)) + 1
            run_dir = stand_in_run(case_name, overrides, n, os.path.join(tmp, "run"))
        paths = snapshots_of(run_dir)
        run = RunDir(run_dir)
        case, particles = run.case(), run.summary().get("particles")
        workers = workers or default_workers(len(paths))
        frames_dir = os.path.join(tmp, "frames")
        os.mkdir(frames_dir)
        render_frames(paths[:1], frames_dir, case, workers=1)  # warm-up: imports, the disc kernel
        vmax = speed_scale(paths)
        t0 = time.perf_counter()
        frames = render_frames(paths, frames_dir, case, workers=workers, vmax=vmax)
        t1 = time.perf_counter()
        container = encoder()
        encode(frames, os.path.join(tmp, f"movie.{container}"), container=container)
        t2 = time.perf_counter()
    emit({"run": str(run_dir) if case_name is None else f"stand-in of {case_name}", "case": case.name,
          "particles": particles,
          "frames": len(frames), "render_s": round(t1 - t0, 3),
          "frames_per_s": round(len(frames) / (t1 - t0), 2), "encode_s": round(t2 - t1, 3), "container": container,
          "workers": workers, "load_average_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
          "machine": machine_info()}, as_json)
