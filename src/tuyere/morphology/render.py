"""Step 1 of the method: a particle snapshot as the image a DEM package exports.

Orthographic view along z: every sphere is a filled disc of its radius,
painted far to near. Two cameras (`CAMERAS`): ``"projection"`` (the default,
as a DEM export) sees every layer from +z; ``"front"`` is a camera at the
front wall (z = 0) that sees only the spheres whose centres lie in the slab
``0 <= z <= slab`` next to it, as a photograph through the wall shows the
beads against it; the image keeps x to the right in both. The tuyere (a box from the left wall to its
tip, ``side`` high) and anything outside the domain are drawn in the wall
colour; the rest is the white background, which the binarisation reads as
void. By default the view is the case's ``morphology.view`` (the bed region
x 0-2.6 m, y 0-1.95 m of the paper slot) at ``morphology.image_size``
(1280 x 960 px, 2.03 mm per pixel).

Pixel ``(row, col)`` covers ``x0 + col*dx .. x0 + (col+1)*dx`` and
``y1 - (row+1)*dy .. y1 - row*dy`` (row 0 at the top); it is painted when
its centre lies within a disc.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tuyere.errors import CaseError
from tuyere.morphology import _kernels

#: The cameras of `render_snapshot` (module docstring).
CAMERAS = ("projection", "front")

#: Default colours (RGB uint8).
BACKGROUND = (255, 255, 255)
PARTICLE = (31, 119, 180)
WALL = (64, 64, 64)


@dataclass(frozen=True)
class View:
    """The rendered window of the x-y plane.

    Attributes
    ----------
    x0, x1, y0, y1 : float
        Window in m.
    width, height : int
        Image size in px.
    """

    x0: float
    x1: float
    y0: float
    y1: float
    width: int
    height: int

    @property
    def dx(self) -> float:
        return (self.x1 - self.x0) / self.width

    @property
    def dy(self) -> float:
        return (self.y1 - self.y0) / self.height

    @property
    def mm_per_px(self) -> float:
        """Pixel size, mm (pixels must be square)."""
        return 1000.0 * self.dx

    def to_pixel(self, x, y):
        """Continuous pixel coordinates (col, row) of points (m); centres at integers."""
        col = (np.asarray(x, float) - self.x0) / self.dx - 0.5
        row = (self.y1 - np.asarray(y, float)) / self.dy - 0.5
        return col, row

    @classmethod
    def from_case(cls, case) -> "View":
        m = case.morphology
        x0, x1, y0, y1 = m.view
        w, h = m.image_size
        view = cls(float(x0), float(x1), float(y0), float(y1), int(w), int(h))
        if x1 <= x0 or y1 <= y0 or w < 1 or h < 1:
            raise CaseError(f"morphology.view {list(m.view)} / image_size {list(m.image_size)}: x0 < x1, y0 < y1 and positive sizes expected")
        if abs(view.dx - view.dy) > 1e-6 * max(view.dx, view.dy):
            raise CaseError(
                f"morphology.view {list(m.view)} at image_size {list(m.image_size)} gives non-square pixels "
                f"({1000 * view.dx:.4g} x {1000 * view.dy:.4g} mm): make (x1-x0)/width equal (y1-y0)/height"
            )
        return view


def tuyere_tip_pixel(case, view: View | None = None) -> tuple[float, float]:
    """(col, row) of the tuyere tip (x = protrusion, y = axis height) in the rendered image."""
    view = view or View.from_case(case)
    col, row = view.to_pixel(case.tuyere.protrusion, case.tuyere.axis_height)
    return float(col), float(row)


def _fill_box(image, view: View, x0, x1, y0, y1, color):
    """Paint the pixels whose centres lie in the box [x0, x1] x [y0, y1] (m)."""
    cols = view.x0 + (np.arange(view.width) + 0.5) * view.dx
    rows_y = view.y1 - (np.arange(view.height) + 0.5) * view.dy
    cm = (cols >= x0) & (cols <= x1)
    rm = (rows_y >= y0) & (rows_y <= y1)
    if cm.any() and rm.any():
        image[np.ix_(rm, cm)] = color


def render_frame(position, radius, *, view: View, tuyere=None, domain=None,
                 colors=PARTICLE, background=BACKGROUND, wall=WALL, slab: float | None = None) -> np.ndarray:
    """Render spheres as filled discs, orthographic along z.

    Parameters
    ----------
    position : ndarray of shape (N, 3)
        Sphere centres, m.
    radius : ndarray of shape (N,)
        Radii, m.
    view : View
        Window and image size.
    tuyere : object with ``outer``, ``protrusion``, ``axis_height`` (m), optional
        Drawn in ``wall`` colour: x from the left edge of the domain to
        ``protrusion``, y within ``outer/2`` of ``axis_height`` (`tuyere.case.Tuyere.outer`).
    domain : object with ``length`` and ``height`` (m), optional
        Pixels outside ``0 <= x <= length``, ``y >= 0`` are drawn as wall.
    colors : (3,) or ndarray of shape (N, 3) of uint8
        One colour for all particles, or one each.
    background, wall : (3,) uint8
    slab : float, optional
        m; the front camera: only spheres with ``0 <= z <= slab`` are drawn,
        seen from the front wall at z = 0 (the nearest, smallest z, on top).
        None: every sphere, seen from +z.

    Returns
    -------
    image : ndarray of uint8, shape (height, width, 3)
    """
    position = np.asarray(position, float).reshape(-1, 3)
    radius = np.broadcast_to(np.asarray(radius, float), (position.shape[0],))
    colors = np.asarray(colors, np.uint8)
    if colors.ndim == 1:
        colors = np.broadcast_to(colors, (position.shape[0], 3))
    if slab is None:
        order = np.argsort(position[:, 2], kind="stable")  # far (small z) first
    else:
        inside = np.flatnonzero((position[:, 2] >= 0.0) & (position[:, 2] <= slab))
        order = inside[np.argsort(-position[inside, 2], kind="stable")]  # far (large z) first
    image = np.empty((view.height, view.width, 3), np.uint8)
    image[...] = np.asarray(background, np.uint8)
    if domain is not None:
        cols_x = view.x0 + (np.arange(view.width) + 0.5) * view.dx
        rows_y = view.y1 - (np.arange(view.height) + 0.5) * view.dy
        image[:, (cols_x < 0) | (cols_x > domain.length)] = wall
        image[rows_y < 0, :] = wall
    col, row = view.to_pixel(position[order, 0], position[order, 1])
    _kernels.draw_discs(image, np.ascontiguousarray(col), np.ascontiguousarray(row),
                        np.ascontiguousarray(radius[order] / view.dx),
                        np.ascontiguousarray(colors[order]))
    if tuyere is not None:
        half = 0.5 * tuyere.outer
        _fill_box(image, view, -np.inf, tuyere.protrusion, tuyere.axis_height - half,
                  tuyere.axis_height + half, wall)
    return image


def camera_slab(case, camera: str | None = None, slab: float | None = None) -> float | None:
    """The slab (m) of a camera for `render_frame`: None for the projection.

    ``camera`` and ``slab`` default to the case's ``morphology.camera`` and
    ``morphology.slab``; the front camera's slab defaults to one largest
    sphere diameter (the layer of spheres touching the front wall, whose
    centres lie one radius from it, and those up to a radius deeper).
    """
    m = case.morphology
    camera = m.camera if camera is None else camera
    if camera not in CAMERAS:
        raise CaseError(f"camera {camera!r}: one of {', '.join(CAMERAS)} expected")
    if camera == "projection":
        return None
    slab = (m.slab if m.slab is not None else 2 * case.particles.radius_max) if slab is None else slab
    if not (0 < slab <= case.domain.thickness):
        raise CaseError(f"slab {slab:g} m: a thickness in (0, domain.thickness = {case.domain.thickness:g} m] expected")
    return float(slab)


def render_snapshot(snapshot, case, *, view: View | None = None, slab: float | None = None, **kwargs) -> np.ndarray:
    """Render a particle snapshot of a run with the case's tuyere, domain and view.

    Parameters
    ----------
    snapshot : dict or path
        ``read_particle_snapshot`` output (``position``, ``radius``) or a path.
    case : tuyere.case.Case
    view : View, optional
        Default `View.from_case(case)`.
    slab : float, optional
        m; the front camera (`render_frame`), e.g. ``camera_slab(case)``.
        None: the projection.
    **kwargs
        Passed to `render_frame` (colours).

    Returns
    -------
    image : ndarray of uint8, shape (H, W, 3)
    """
    if not isinstance(snapshot, dict):
        from tuyere.io.snapshots import read_particle_snapshot

        snapshot = read_particle_snapshot(snapshot)
    view = view or View.from_case(case)
    return render_frame(snapshot["position"], snapshot["radius"], view=view,
                        tuyere=case.tuyere, domain=case.domain, slab=slab, **kwargs)
