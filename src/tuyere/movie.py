"""The blast as a movie: every particle snapshot of a run as one frame (``tuyere movie RUN``).

A frame is the snapshot as the morphology renders it (`tuyere.pictures.draw_snapshot`: the discs seen
along z, the tuyere and the walls in grey), each sphere coloured by its speed |v| (m/s) on one colour
scale for the whole movie (`speed_scale`), with its colour bar; over it the gas velocity as arrows
(`gas_arrows`: the interstitial velocity averaged over the slot's thickness, or on the cell layer of a
chosen z) where the run stored a gas snapshot at that time, and the time stamp; from the start of the
morphology window on, the void's P > 50 % boundary over that window (`tuyere.fieldmaps.void_boundary`,
where the run has its morphology) dashed in black.

The frames render in parallel over the cores (`render_frames`): contiguous ranges of frames, one per
worker process (``spawn``ed: the parent has run numba's threads, which a fork would copy half-held),
the first range in the calling process itself; each writes ``frame_NNNNNN.png`` into a temporary
folder inside the run folder (`tuyere.io.rundir.MOVIE_FRAMES_PREFIX`), and the movie is encoded from
them in frame order, so the order never depends on which worker finishes first.

The encoder is matplotlib's `FFMpegWriter` driving the system's ffmpeg (Debian's ``/usr/bin/ffmpeg``,
found on PATH or at ``rcParams["animation.ffmpeg_path"]``): H.264 in MP4 at yuv420p, which browsers
play. It was chosen over imageio-ffmpeg because matplotlib is already a dependency and imageio-ffmpeg
would add a package that downloads or bundles an ffmpeg binary of its own for what the system's does.
Where `FFMpegWriter.isAvailable` finds no ffmpeg, the fallback is an animated GIF written by Pillow
(matplotlib's own dependency) from the same PNG frames, ``movie.gif``.

A movie is written only over the run's own: a file at the movie's path that ``summary.json``'s
``movie`` does not name with its SHA-256 is the user's, and is refused (`CaseError`, exit 2).
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from tuyere.errors import CaseError
from tuyere.fieldmaps import draw_void, void_boundary
from tuyere.io import rundir
from tuyere.io.rundir import MOVIE_FRAMES_PREFIX, RunDir, atomic_path

#: frames per second of the movie (a frame is one time.frame_interval: 0.02 s of blast plays in 0.1 s)
FPS = 10
#: the frame's width, px (its height follows the view's aspect; both even, as H.264 at yuv420p needs)
WIDTH_PX = 960
DPI = 100
#: the colour scale's top: this percentile of the speeds of each frame, the largest over the frames
SPEED_PERCENTILE = 99.0
#: at most this many arrows across the view
ARROWS_ACROSS = 24
#: frames a worker process is given at the least: a spawned process takes ~3 s to start (imports, the
#: kernel) against ~0.1 s a frame, so a second one pays from ~60 frames (the 51 of `tuyere demo` render
#: in the calling process alone)
MIN_FRAMES_PER_WORKER = 64
CMAP = "viridis"


def speed_scale(paths) -> float:
    """The top of the speed colour scale, m/s: the largest over the snapshots of each one's
    `SPEED_PERCENTILE`-th percentile of |v| (a few ejected spheres do not wash out the bed), at least 1 mm/s."""
    import h5py

    top = 0.0
    for p in paths:
        try:
            with h5py.File(p, "r") as f:
                v = f["velocity"][...]
        except (OSError, KeyError) as err:
            raise CaseError(f"{p}: not a readable particle snapshot ({err})") from None
        if len(v):
            top = max(top, float(np.percentile(np.linalg.norm(v, axis=1), SPEED_PERCENTILE)))
    return max(top, 1e-3)


#: the frame's margins around the view, px: left, right (the colour bar), bottom, top (the time)
MARGINS_PX = (70, 120, 50, 30)


def frame_size(view) -> tuple[int, int]:
    """(width, height) of a frame, px, both even: `WIDTH_PX` wide, the view in it at its own aspect
    within `MARGINS_PX`."""
    left, right, bottom, top = MARGINS_PX
    height = (WIDTH_PX - left - right) * view.height / view.width + bottom + top
    return WIDTH_PX, 2 * int(math.ceil(height / 2))


def reference_speed(case) -> float:
    """The gas speed drawn as one arrow spacing long, m/s: half the largest blast velocity (the jet's
    arrows then reach about two spacings)."""
    return 0.5 * max((p.velocity for p in case.plateaus()), default=1.0) or 1.0


def gas_arrows(u: np.ndarray, spacing, origin, view, z: float | None = None):
    """Where and which gas arrows to draw: ``(x, y, ux, uy)`` at the centres of every k-th cell column
    and row inside the view (m, m/s), k such that at most `ARROWS_ACROSS` lie across it.

    ``u`` is the cell-centred interstitial velocity (nx, ny, nz, 3) m/s; its x and y components are
    averaged over z (the slot's thickness, as the projection sees it), or taken on the cell layer that
    holds ``z`` (m).
    """
    nx, ny, nz = u.shape[:3]
    if z is None:
        plane = u[..., :2].mean(axis=2)
    else:
        k = int(np.clip(np.floor((z - origin[2]) / spacing[2]), 0, nz - 1))
        plane = u[:, :, k, :2]
    xc = origin[0] + (np.arange(nx) + 0.5) * spacing[0]
    yc = origin[1] + (np.arange(ny) + 0.5) * spacing[1]
    ix = np.flatnonzero((xc >= view.x0) & (xc <= view.x1))
    iy = np.flatnonzero((yc >= view.y0) & (yc <= view.y1))
    step = max(1, int(math.ceil(len(ix) / ARROWS_ACROSS)))
    ix, iy = ix[step // 2::step], iy[step // 2::step]
    X, Y = np.meshgrid(xc[ix], yc[iy], indexing="ij")
    sub = plane[np.ix_(ix, iy)]
    return X, Y, sub[..., 0], sub[..., 1], step * spacing[0]


def draw_frame(path, snapshot: dict, case, view, *, vmax: float, gas=None, z: float | None = None,
               void=None) -> Path:
    """One frame as PNG at ``path`` (`frame_size`): ``snapshot`` (`read_particle_snapshot`) coloured by
    speed on [0, ``vmax``] m/s, ``gas`` = ``(u, spacing, origin)`` as arrows (`gas_arrows`) and the
    ``void``'s boundary (bool (H, W) over ``view``, `tuyere.fieldmaps.draw_void`) when given."""

    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    from tuyere.pictures import draw_snapshot

    norm, cmap = Normalize(0.0, vmax), plt.get_cmap(CMAP)
    speed = np.linalg.norm(snapshot["velocity"], axis=1)
    colours = (255 * cmap(norm(speed))[:, :3]).round().astype(np.uint8)
    w, h = frame_size(view)
    left, right, bottom, top = MARGINS_PX
    fig = plt.figure(figsize=(w / DPI, h / DPI), dpi=DPI)  # a fixed layout: one draw a frame
    ax = fig.add_axes((left / w, bottom / h, (w - left - right) / w, (h - bottom - top) / h))
    cax = fig.add_axes(((w - right + 15) / w, bottom / h, 18 / w, (h - bottom - top) / h))
    draw_snapshot(ax, snapshot, case, view, colors=colours)
    if gas is not None:
        x, y, ux, uy, spacing = gas_arrows(*gas, view, z=z)
        ref = reference_speed(case)
        q = ax.quiver(x, y, ux, uy, angles="xy", scale_units="xy", scale=ref / spacing, color="tab:red",
                      width=0.0025, zorder=4)
        ax.quiverkey(q, 0.98, 1.015, ref, f"gas {ref:g} m/s", labelpos="W", coordinates="axes",
                     fontproperties={"size": 8})
    draw_void(ax, void, view, colors="black", linestyles="--", linewidths=1.6)
    ax.set_xlim(view.x0, view.x1)
    ax.set_ylim(view.y0, view.y1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{case.name}: t = {snapshot['time']:.3f} s"
                 + ("   (dashed: the void at P > 50 % over the morphology window)" if void is not None else ""),
                 fontsize=10, loc="left")
    fig.colorbar(ScalarMappable(norm, cmap), cax=cax, label="particle speed (m/s)", extend="max")
    fig.savefig(path, format="png", dpi=DPI, pil_kwargs={"compress_level": 1})  # a temporary file: fast
    plt.close(fig)
    return Path(path)


def frame_name(index: int) -> str:
    return f"frame_{index:06d}.png"


def _render_range(paths, first: int, out_dir, case, vmax: float, z: float | None, void=None) -> int:
    """Render the snapshots ``paths`` as frames ``first``, ``first + 1``, ... into ``out_dir``; the
    ``void`` (`draw_frame`) on the frames from the morphology window's start on."""
    from tuyere.gas.io import read_gas_fields
    from tuyere.io.snapshots import gas_snapshot_of, read_particle_snapshot
    from tuyere.morphology.render import View

    view = View.from_case(case)
    t0 = case.morphology.window[0] - 1e-9 * max(1.0, abs(case.morphology.window[0]))
    for i, p in enumerate(paths, start=first):
        gas_path = gas_snapshot_of(p)
        gas = None
        if gas_path.is_file():
            _, fields, spacing, origin = read_gas_fields(gas_path, ("u",))
            gas = (fields["u"], spacing, origin)
        snap = read_particle_snapshot(p)
        draw_frame(Path(out_dir) / frame_name(i), snap, case, view, vmax=vmax, gas=gas, z=z,
                   void=void if snap["time"] >= t0 else None)
    return len(paths)


def default_workers(n_frames: int) -> int:
    """Worker processes for ``n_frames``: the usable cores, at most one per `MIN_FRAMES_PER_WORKER` frames."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(cores, n_frames // MIN_FRAMES_PER_WORKER))


def render_frames(paths, out_dir, case, *, workers: int | None = None, z: float | None = None,
                  vmax: float | None = None, void=None) -> list[Path]:
    """Every snapshot of ``paths`` as ``out_dir/frame_NNNNNN.png`` (`draw_frame`, with the ``void`` from
    the morphology window on), in parallel.

    ``workers`` (default `default_workers`) contiguous ranges of frames: the first rendered in this
    process, the others in spawned processes at the same time. Returns the frames in order.
    """
    paths = list(paths)
    vmax = speed_scale(paths) if vmax is None else vmax
    workers = max(1, min(workers or default_workers(len(paths)), len(paths)))
    bounds = np.linspace(0, len(paths), workers + 1).round().astype(int)
    ranges = [(paths[a:b], int(a)) for a, b in zip(bounds[:-1], bounds[1:])]
    if workers == 1:
        _render_range(*ranges[0], out_dir, case, vmax, z, void)
    else:
        with ProcessPoolExecutor(workers - 1, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(_render_range, chunk, first, out_dir, case, vmax, z, void)
                       for chunk, first in ranges[1:]]
            _render_range(*ranges[0], out_dir, case, vmax, z, void)
            for f in futures:
                f.result()
    return [Path(out_dir) / frame_name(i) for i in range(len(paths))]


def encoder() -> str:
    """``mp4`` where matplotlib's `FFMpegWriter` finds ffmpeg, else ``gif`` (Pillow)."""
    from matplotlib.animation import FFMpegWriter

    return "mp4" if FFMpegWriter.isAvailable() else "gif"


def encode(frames, path, *, container: str, fps: float = FPS) -> Path:
    """The PNG ``frames`` (all of one size), in order, as a movie at ``path`` (atomically).

    ``mp4``: matplotlib's `FFMpegWriter` (H.264, yuv420p), fed each frame through a figure of the
    frame's size that holds it pixel for pixel (`Figure.figimage` of its RGBA pixels at 1 dpi: the
    writer's frame is then exactly w x h px); ``gif``: Pillow, each frame for 1/``fps`` s, looping.
    """
    from PIL import Image

    frames = list(frames)
    with atomic_path(path) as tmp:
        if container == "gif":
            images = [Image.open(f).convert("RGB") for f in frames]
            images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                           duration=int(round(1000 / fps)), loop=0)
            return Path(path)
        from matplotlib.animation import FFMpegWriter

        def rgba(f):
            with Image.open(f) as im:
                return np.asarray(im.convert("RGBA"))

        first = rgba(frames[0])
        fig = plt.figure(figsize=(first.shape[1], first.shape[0]), dpi=1)
        image = fig.figimage(first)
        writer = FFMpegWriter(fps=fps, codec="h264", extra_args=["-f", "mp4"])
        try:
            with writer.saving(fig, str(tmp), 1):
                for f in frames:
                    image.set_data(rgba(f))
                    writer.grab_frame()
        except (OSError, RuntimeError) as err:  # ffmpeg gone or failed (matplotlib's CalledProcessError)
            raise rundir.write_error(path, err) from None
        finally:
            plt.close(fig)
    return Path(path)


def _owned(run: RunDir, path: Path) -> bool:
    """``path`` is absent, or the run's own movie: summary.json's ``movie`` names it with its SHA-256."""
    if not path.exists():
        return True
    rec = run.summary().get("movie") or {}
    return (Path(rec.get("path", "")).name == path.name and path.parent.resolve() == run.path.resolve()
            and path.is_file() and rec.get("sha256") == rundir.file_sha256(path))


def snapshots_of(run_dir) -> list[Path]:
    """The particle snapshots of a run folder; `CaseError` (one line naming the path) for a folder that
    is not a run, or a run with none."""
    from tuyere.io.snapshots import list_snapshots

    run = RunDir(run_dir)
    if not run.is_run():
        raise CaseError(f"{run_dir}: not a tuyere run folder (no summary.json)")
    paths = list_snapshots(run_dir)
    if not paths:
        raise CaseError(f"{run.path / rundir.SNAPSHOT_DIR}: no particle snapshots (p_NNNNNN.h5); nothing to film")
    return paths


def write_movie(run_dir, case=None, *, out=None, workers: int | None = None, fps: float = FPS,
                z: float | None = None) -> dict:
    """Render every particle snapshot of ``run_dir`` and encode the movie; returns what was done.

    Written to ``out`` or the run's `RunDir.movie` (``movie.mp4``, ``movie.gif`` without an encoder); the
    run's own movie is recorded in summary.json's ``movie`` (path, SHA-256, frames, container, fps). A
    file already at the path that is not the run's own (`_owned`), or an ``out`` that exists, is
    refused before anything is rendered (`CaseError`). Holds the run's lock.

    Returns ``{"path", "frames", "container", "workers", "render_s", "encode_s"}``.
    """
    run = RunDir(run_dir)
    paths = snapshots_of(run_dir)
    case = case if case is not None else run.case()
    container = encoder()
    path = Path(out) if out is not None else run.movie(container)
    if out is not None and path.exists():
        raise CaseError(f"--out {path}: exists; a new file expected (nothing was written)")
    if out is None and not _owned(run, path):
        raise CaseError(f"{path}: a file this run did not write (summary.json's movie does not name it with its "
                        "checksum); move it away or give --out FILE")
    workers = max(1, min(workers or default_workers(len(paths)), len(paths)))
    with run.lock():
        try:
            frames_dir = Path(tempfile.mkdtemp(prefix=MOVIE_FRAMES_PREFIX, dir=run.path))
        except OSError as err:
            raise rundir.write_error(run.path / MOVIE_FRAMES_PREFIX, err) from None
        try:
            t0 = time.perf_counter()
            frames = render_frames(paths, frames_dir, case, workers=workers, z=z, void=void_boundary(run_dir))
            t1 = time.perf_counter()
            encode(frames, path, container=container, fps=fps)
            t2 = time.perf_counter()
        finally:
            shutil.rmtree(frames_dir, ignore_errors=True)
        if out is None:
            run.update(movie={"path": str(path), "sha256": rundir.file_sha256(path), "frames": len(frames),
                              "container": container, "fps": fps})
            run.log(f"movie: {len(frames)} frames, {path.name}, rendered in {t1 - t0:.1f} s on {workers} workers, "
                    f"encoded in {t2 - t1:.1f} s")
    return {"path": str(path), "frames": len(frames), "container": container, "workers": workers,
            "render_s": t1 - t0, "encode_s": t2 - t1}


#: the stored frames of the short blast a stand-in run (`stand_in_run`) repeats
STAND_IN_FRAMES = 3


def stand_in_run(case_name: str, overrides, frames: int, run_dir) -> Path:
    """A run folder of ``frames`` particle and gas snapshots of the case (a preset or file, with its
    ``overrides``) for timing the movie where no long run
    is at hand: the case blown from its (cached) settled bed for `STAND_IN_FRAMES` frames (a real coupled
    start, its morphology and maps; no movie), then those snapshots repeated in turn, renumbered and
    restamped at ``time.frame_interval`` apart. Each frame then draws the case's particles, view, image
    size and gas grid as a run of that length would; the bed does not move on from its first frames."""
    import h5py

    from tuyere import runner
    from tuyere.case import load_case
    from tuyere.io.snapshots import list_snapshots, snapshot_path

    dt = load_case(case_name, list(overrides)).time.frame_interval
    end = (STAND_IN_FRAMES - 1) * dt
    short = load_case(case_name, [*overrides, f"time.end={end!r}", f"morphology.window=[0.0, {end!r}]"])
    runner.blast_case(short, run_dir, quiet=True)
    made = [(p, snapshot_path(run_dir, int(p.stem[2:]), "g")) for p in list_snapshots(run_dir)]
    for i in range(len(made), frames):
        for src, kind in zip(made[i % len(made)], "pg"):
            dst = snapshot_path(run_dir, i, kind)
            shutil.copyfile(src, dst)
            with h5py.File(dst, "r+") as f:
                f.attrs["time"] = i * dt
    return Path(run_dir)
