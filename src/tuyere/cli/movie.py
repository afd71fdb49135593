"""``tuyere movie`` and ``tuyere bench movie``: the blast of a run folder as a movie."""

from __future__ import annotations

import os
import tempfile
import time

import click

from tuyere.cli.options import emit, json_option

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
@click.argument("run_dir", metavar="RUN", type=click.Path(file_okay=False))
@workers_option
@json_option
def bench_movie(run_dir, workers, as_json):
    """Time the rendering of RUN's frames (no movie written; the frames go to a temporary folder).

    render_s is the wall time of every frame as PNG over the workers, encode_s that of the MP4 (or
    GIF) from them; the numba kernel and the imports are loaded before the clock starts.
    """
    from tuyere.io.rundir import RunDir
    from tuyere.machine import machine_info
    from tuyere.movie import default_workers, encode, encoder, render_frames, snapshots_of, speed_scale

    paths = snapshots_of(run_dir)
    case = RunDir(run_dir).case()
    workers = workers or default_workers(len(paths))
    with tempfile.TemporaryDirectory(prefix="tuyere-bench-movie-") as tmp:
        render_frames(paths[:1], tmp, case, workers=1)  # warm-up: imports, the disc kernel
        vmax = speed_scale(paths)
        t0 = time.perf_counter()
        frames = render_frames(paths, tmp, case, workers=workers, vmax=vmax)
        t1 = time.perf_counter()
        container = encoder()
        encode(frames, os.path.join(tmp, f"movie.{container}"), container=container)
        t2 = time.perf_counter()
    emit({"run": str(run_dir), "case": case.name, "frames": len(frames), "render_s": round(t1 - t0, 3),
          "frames_per_s": round(len(frames) / (t1 - t0), 2), "encode_s": round(t2 - t1, 3), "container": container,
          "workers": workers, "load_average_1min": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
          "machine": machine_info()}, as_json)
