"""Quick-look pictures of a bed (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import EllipseCollection
from matplotlib.patches import Rectangle

from tuyere.io.rundir import atomic_path
from tuyere.schedule import label


def _save(fig, path) -> Path:
    """Write ``fig`` as PNG at ``path`` atomically and close it."""
    fig.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path


def bed_picture(path: str | Path, position: np.ndarray, radius: np.ndarray, case, *, title: str = "",
                speed: np.ndarray | None = None) -> Path:
    """Side view (along z) of the spheres as discs, the tuyere in grey; PNG at ``path``.

    Discs are coloured by ``speed`` (m/s) when given, else by depth z.
    """
    d, t = case.domain, case.tuyere
    top = min(d.height, max(position[:, 1].max() + 4 * radius.max(), t.axis_height * 2))
    fig, ax = plt.subplots(figsize=(6, min(max(5 * top / d.length, 2.5), 10) + 0.8), dpi=150)
    colour = speed if speed is not None else position[:, 2]
    diam = 2 * radius
    coll = EllipseCollection(diam, diam, np.zeros_like(diam), units="xy", offsets=position[:, :2],
                             offset_transform=ax.transData, array=colour, cmap="viridis", linewidths=0)
    ax.add_collection(coll)
    ax.add_patch(Rectangle((0, t.axis_height - t.outer / 2), t.protrusion, t.outer, color="0.4", zorder=3))
    ax.set_xlim(0, d.length)
    ax.set_ylim(0, top)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    fig.colorbar(coll, ax=ax, label="speed (m/s)" if speed is not None else "z (m)", fraction=0.04, pad=0.02)
    return _save(fig, path)


def draw_snapshot(ax, snapshot: dict, case, view, **colours):
    """A particle snapshot drawn into ``ax`` as the morphology renders it (`render_snapshot`: discs seen
    along z, the tuyere and the walls in grey), in metres over the case's view; ``colours`` go to
    `render_frame` (``colors``: one RGB uint8 per sphere). Returns the image artist."""
    from tuyere.morphology.render import render_snapshot

    return ax.imshow(render_snapshot(snapshot, case, view=view, **colours), extent=(view.x0, view.x1, view.y0, view.y1))


def frame_strip(path: str | Path, run_dir: str | Path, case, *, n: int = 6) -> Path:
    """``n`` rendered frames of a run, evenly spaced in time, side by side; PNG at ``path``."""
    from tuyere.io.snapshots import list_snapshots, read_particle_snapshot
    from tuyere.morphology.render import View

    snaps = list_snapshots(run_dir)
    picks = [snaps[int(round(i))] for i in np.linspace(0, len(snaps) - 1, min(n, len(snaps)))]
    view = View.from_case(case)
    fig, axes = plt.subplots(1, len(picks), figsize=(2.6 * len(picks), 2.6 * view.height / view.width + 0.5),
                             dpi=150, squeeze=False)
    for ax, p in zip(axes[0], picks):
        snap = read_particle_snapshot(p)
        draw_snapshot(ax, snap, case, view)
        ax.set_title(f"t = {snap['time']:.2f} s", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(f"{case.name}: {label(case.plateaus())} blast", fontsize=9)
    return _save(fig, path)
