"""The gas grid: a cell-centred Cartesian grid with staggered (MAC) faces.

Cells ``(i, j, k)`` of size ``h = (hx, hy, hz)`` cover the box from the
origin. Scalars (p, ε, k, ε_t, ν_t) live at cell centres; the velocity
component along axis ``a`` lives on the faces normal to ``a``: an array of
shape ``n`` with ``n[a] + 1`` entries along ``a`` (face ``i`` between cells
``i - 1`` and ``i``), or ``n[a]`` when the axis is periodic (face ``0`` between
the last cell and the first).

Each axis has a boundary type at its low and high end: ``WALL`` (no-slip),
``OUTLET`` (fixed pressure) or ``PERIODIC`` (both ends). A case's grid has
walls in x and on the floor, the pressure outlet at the top and periodic z.
Cells whose centre lies inside the tuyere (a square box, or a round pipe) are
blocked (solid); the faces of the tuyere tip (normal x, at the first column of
cells past it) are the velocity inlet. Other solids and inlets of any
cross-section go on a grid with `GasGrid.with_geometry` (`tuyere.gas.solids`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tuyere.errors import CaseError
from tuyere.gas import _kernels as K
from tuyere.gas.solids import Cylinder, Disk, inlet_axis

WALL, OUTLET, PERIODIC = K.WALL, K.OUTLET, K.PERIODIC
_BC_NAMES = {"wall": WALL, "outlet": OUTLET, "periodic": PERIODIC}

#: how far the cells an opening covers may be from its width (the blast's flow scales with it)
INLET_WIDTH_TOLERANCE = 0.05
#: how far the faces a round opening covers may be from its area: the bound the square's two
#: widths put on its area, (1 + 0.05)² - 1
INLET_AREA_TOLERANCE = (1 + INLET_WIDTH_TOLERANCE) ** 2 - 1


def covered_width(n: int, extent: float, centre: float, side: float) -> float:
    """Width of the cells of ``n`` over ``extent`` whose centres lie within ``side``/2 of ``centre``, m."""
    h = extent / n
    return float(np.sum(np.abs((np.arange(n) + 0.5) * h - centre) < 0.5 * side)) * h


def _check_opening(axis: str, n: int, extent: float, centre: float, side: float) -> None:
    """`CaseError` naming gas.cells when the opening's cells along ``axis`` miss its width by > the tolerance."""
    ratio = covered_width(n, extent, centre, side) / side
    if abs(ratio - 1) <= INLET_WIDTH_TOLERANCE:
        return
    fits = [m for m in range(1, 4 * n + 8)
            if abs(covered_width(m, extent, centre, side) / side - 1) <= INLET_WIDTH_TOLERANCE]
    hint = f"; e.g. {min(fits, key=lambda m: abs(m - n))} cells in {axis}" if fits else ""
    raise CaseError(f"gas.cells: the tuyere's {side * 1e3:.4g} mm opening covers {ratio:.0%} of its width in {axis} "
                    f"on {n} cells ({extent / n * 1e3:.4g} mm each), so the blast would carry {ratio:.0%} of its "
                    f"flow there; choose cells whose centres it covers in whole{hint}, or move the tuyere")


@dataclass(frozen=True, eq=False)
class GasGrid:
    """Geometry, boundary types, blocked cells and inlet faces of the gas.

    Attributes
    ----------
    shape : tuple of int
        Cells ``(nx, ny, nz)``.
    spacing : tuple of float
        Cell size ``(hx, hy, hz)``, m.
    bc : tuple of (int, int)
        Boundary type (``WALL``, ``OUTLET``, ``PERIODIC``) at the low and high
        end of each axis.
    blocked : ndarray of bool, shape (nx, ny, nz)
        Solid cells (the tuyere); no gas, no unknowns.
    inlet_axis : int
        Axis the inlet faces are normal to (0 for the tuyere tip).
    inlet : ndarray of bool, face shape of `inlet_axis`
        Faces where the inlet velocity is imposed (flow towards
        `inlet_direction`).
    origin : tuple of float
        Low corner, m.
    inlet_direction : int
        +1 (the gas enters towards +axis) or -1.
    """

    shape: tuple[int, int, int]
    spacing: tuple[float, float, float]
    bc: tuple[tuple[int, int], tuple[int, int], tuple[int, int]]
    blocked: np.ndarray
    inlet_axis: int = 0
    inlet: np.ndarray | None = None
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inlet_direction: int = 1
    _cache: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------ building
    @classmethod
    def box(cls, lengths, cells, bc=("wall", ("wall", "outlet"), "periodic"), *,
            blocked=None, inlet_axis=0, inlet=None) -> GasGrid:
        """A grid over ``[0, lengths]`` with boundary names per axis.

        ``bc`` holds per axis ``"wall"``, ``"periodic"`` or a ``(low, high)``
        pair of ``"wall"``/``"outlet"``.
        """
        shape = tuple(int(c) for c in cells)
        codes = []
        for b in bc:
            lo, hi = (b, b) if isinstance(b, str) else b
            if (lo == "periodic") != (hi == "periodic"):
                raise ValueError("periodic must be set on both ends of an axis")
            codes.append((_BC_NAMES[lo], _BC_NAMES[hi]))
        spacing = tuple(float(L) / n for L, n in zip(lengths, shape))
        blocked = np.zeros(shape, bool) if blocked is None else np.asarray(blocked, bool)
        grid = cls(shape, spacing, tuple(codes), blocked, inlet_axis, inlet)
        if inlet is None:
            object.__setattr__(grid, "inlet", np.zeros(grid.face_shape(inlet_axis), bool))
        return grid

    @classmethod
    def from_case(cls, case) -> GasGrid:
        """The grid of ``case.gas.cells`` over the slot, tuyere blocked; z periodic,
        or walls with ``walls.front_back`` (``gas.front_back`` overrides it).

        ``tuyere.shape = "square"``: a cell is blocked when its centre lies
        inside the tuyere box (x < protrusion, |y - axis| < side/2,
        |z - thickness/2| < side/2; in 2D, nz = 1, the box spans the
        thickness, so there the tuyere must be as wide as the slot). The inlet
        is the set of x-faces at the tip (the first face past the blocked
        columns). The discrete tip lies within half a cell of
        ``tuyere.protrusion`` by construction; the opening's cells must make up
        its width in y and in z to `INLET_WIDTH_TOLERANCE` (the flow of the
        blast is the inlet velocity times their area), else `CaseError` naming
        ``gas.cells``. ``"round"``: `_round_tuyere`.

        The ``[[walls.mesh]]`` of ``gas = true`` are solids of the gas too: the cells whose centre lies
        inside one are blocked (`tuyere.gas.solids.Mesh`, staircased), e.g. the bed's outside in a round or
        sector model; a mesh that blocks a cell in front of the tuyere's opening is refused (`with_geometry`).
        """
        grid = cls._with_tuyere(case)
        solids = [m for m in case.walls.mesh if m.gas]
        if not solids:
            return grid
        from tuyere.gas.solids import Mesh
        from tuyere.particles.mesh import read_stl

        meshes = [Mesh(*read_stl(m.file, scale=m.scale, closed=True, name=m.name)) for m in solids]
        out = grid.with_geometry(meshes)
        front = grid.inlet_cells()
        if front is not None and out.blocked[front].any():
            names = [m.name for m in solids]
            raise CaseError(f"walls.mesh {names}: gas = true blocks gas cells in front of the tuyere's opening; "
                            "the blast would be blocked")
        return out

    @classmethod
    def _with_tuyere(cls, case) -> GasGrid:
        """`from_case` without the meshes' solids: the box of ``gas.cells``, the tuyere's cells and its inlet."""
        d, t = case.domain, case.tuyere
        walled = case.walls.front_back if case.gas.front_back is None else case.gas.front_back == "walls"
        bc_z = "wall" if walled else "periodic"
        if t.half and not walled:
            raise CaseError("gas.front_back: tuyere.placement = \"front\" puts the opening in the front wall; "
                            "the gas needs walls in z there, not periodic")
        grid = cls.box((d.length, d.height, d.thickness), case.gas.cells, bc=("wall", ("wall", "outlet"), bc_z))
        xc, yc, zc = grid.centres()
        n_tip = int(np.sum(xc < t.protrusion))
        nx, ny, nz = grid.shape
        tip_blocked = CaseError(f"tuyere.protrusion: the tip at {t.protrusion} m rounds to the right wall on "
                                f"{nx} cells; the inlet would be blocked")
        if t.shape == "round":
            if n_tip >= nx:
                raise tip_blocked
            return grid._round_tuyere(case, n_tip > 0)
        in_y = np.abs(yc - t.axis_height) < 0.5 * t.side
        in_z = np.abs(zc - 0.5 * d.thickness) < 0.5 * t.side if grid.shape[2] > 1 else np.ones(1, bool)
        if not in_y.any():
            need = int(np.ceil(d.height / t.side))
            raise CaseError(f"gas.cells: cells of {grid.spacing[1]:.4g} m in y are too coarse for the "
                            f"tuyere (side {t.side} m covers no cell centre); at least {need} cells in y expected")
        if not in_z.any():
            raise CaseError(f"gas.cells: cells of {grid.spacing[2]:.4g} m in z are too coarse for the "
                            f"tuyere (side {t.side} m covers no cell centre); more cells in z expected")
        _check_opening("y", ny, d.height, t.axis_height, t.side)
        _check_opening("z", nz, d.thickness, 0.5 * d.thickness, t.side)
        if n_tip >= nx:
            raise tip_blocked
        blocked = np.zeros(grid.shape, bool)
        box = in_y[:, None] & in_z[None, :]
        blocked[:n_tip] = box[None]
        inlet = np.zeros(grid.face_shape(0), bool)
        inlet[n_tip] = box
        return cls(grid.shape, grid.spacing, grid.bc, blocked, 0, inlet)

    def _round_tuyere(self, case, protrudes: bool) -> GasGrid:
        """The round tuyere on this empty grid: a pipe of inner diameter D = ``tuyere.diameter`` and
        wall ``tuyere.wall_thickness`` along x from the left wall to ``tuyere.protrusion``, its axis at
        (``tuyere.axis_height``, thickness/2); the disk of diameter D at its tip is the inlet.

        The pipe's cells are those whose centre lies within D/2 + wall of the axis (its wall and its
        bore: the gas in the bore is not solved, the blast enters at the tip, as the square's does).
        The blast keeps its velocity on the faces the disk covers, so its flow is the velocity times
        their area; that area must be the disk's πD²/4 to `INLET_AREA_TOLERANCE`, else `CaseError`
        naming ``gas.cells``. A tip within half a cell of the left wall (``protrudes`` False) is an
        opening in the wall, with no pipe cells. With ``tuyere.placement = "front"`` the axis lies in the
        front wall z = 0: the pipe's cells and the disk's faces are their halves in z > 0, and the faces' area
        must be the half disk's πD²/8.
        """
        d, t = case.domain, case.tuyere
        axis = (0.0, t.axis_height, t.axis_z(d.thickness))
        pipe = Cylinder(start=(0.0,) + axis[1:], direction=(1.0, 0.0, 0.0),
                        radius=0.5 * t.diameter + t.wall_thickness, length=t.protrusion)
        tip = Disk(centre=(t.protrusion,) + axis[1:], normal=(1, 0, 0), radius=0.5 * t.diameter)
        faces = tip.contains(*np.meshgrid(self.centres()[1] - axis[1], self.centres()[2] - axis[2],
                                          indexing="ij")).sum()
        ratio = faces * self.face_area(0) / t.area
        if abs(ratio - 1) > INLET_AREA_TOLERANCE:
            raise CaseError(f"gas.cells: the tuyere's {t.diameter * 1e3:.4g} mm {'half ' if t.half else ''}round "
                            f"opening covers {faces} faces "
                            f"of {self.spacing[1] * 1e3:.4g} x {self.spacing[2] * 1e3:.4g} mm, {ratio:.0%} of its "
                            f"area, so the blast would carry {ratio:.0%} of its flow; finer cells in y and z expected "
                            f"(within {INLET_AREA_TOLERANCE:.0%})")
        return self.with_geometry([pipe] if protrudes else [], tip)

    def with_geometry(self, solids=(), inlet=None) -> GasGrid:
        """This grid with the cells of ``solids`` blocked and the faces of ``inlet`` the inlet.

        ``solids``: objects with ``contains(points (N, 3)) -> bool (N,)`` (`tuyere.gas.solids`); a
        cell is blocked when its centre is inside one (staircased). ``inlet``: a `tuyere.gas.solids`
        inlet (`Disk`, `Annulus`, `Rectangle`): its faces are those of the face plane normal to its
        normal nearest its centre (the plane past the cells whose centres lie below the centre)
        whose centres lie in its shape; the gas enters along the normal, at the inlet velocity on
        each face (the flow is that velocity times `inlet_area`, the resolved area).

        Raises `CaseError` for a solid that covers no cell centre (outside the domain, or thinner
        than a cell), an inlet whose normal is not ± an axis, whose centre lies outside the domain,
        that covers no face, or whose faces do not lie on a domain boundary or the face of a solid
        with gas in front of them.
        """
        blocked = self.blocked.copy()
        points = np.stack(np.meshgrid(*self.centres(), indexing="ij"), axis=-1).reshape(-1, 3)
        for n, solid in enumerate(solids):
            inside = np.asarray(solid.contains(points), bool).reshape(self.shape)
            if not inside.any():
                raise CaseError(f"solid {n} ({type(solid).__name__}): covers no cell centre of the grid "
                                f"(cells of {' x '.join(f'{h:.4g}' for h in self.spacing)} m); it lies outside the "
                                "domain or is thinner than a cell")
            blocked |= inside
        if inlet is None:
            return type(self)(self.shape, self.spacing, self.bc, blocked, self.inlet_axis, self.inlet, self.origin,
                              self.inlet_direction)
        a, sign = inlet_axis(inlet.normal)
        c = np.asarray(inlet.centre, float)
        lo, hi = np.asarray(self.origin), np.asarray(self.origin) + np.asarray(self.lengths)
        if np.any(c < lo) or np.any(c > hi):
            raise CaseError(f"inlet: centre {tuple(c.tolist())} m lies outside the domain "
                            f"{tuple(lo.tolist())}-{tuple(hi.tolist())} m")
        plane = int(np.sum(self.centres()[a] < c[a]))
        others = [b for b in range(3) if b != a]
        ca, cb = (self.centres()[b] - c[b] for b in others)
        shape = inlet.contains(*np.meshgrid(ca, cb, indexing="ij"))
        where = f"the plane {'xyz'[a]} = {self.origin[a] + plane * self.spacing[a]:.6g} m"
        if not shape.any():
            raise CaseError(f"inlet: its {type(inlet).__name__.lower()} covers no face centre in {where} (cells of "
                            f"{self.spacing[others[0]]:.4g} x {self.spacing[others[1]]:.4g} m); finer cells or a "
                            "larger opening expected")
        faces = np.zeros(self.face_shape(a), bool)
        np.moveaxis(faces, a, 0)[plane % faces.shape[a]] = shape
        grid = type(self)(self.shape, self.spacing, self.bc, blocked, a, faces, self.origin, sign)
        behind, front = grid._beside_inlet(-sign), grid._beside_inlet(sign)
        if front is None or blocked[front].any():
            raise CaseError(f"inlet: {where} has no gas in front of it along its normal "
                            f"{tuple(inlet.normal)}: the inlet would be blocked")
        if behind is not None and not blocked[behind].all():
            raise CaseError(f"inlet: {where} is neither a domain boundary nor the face of a solid: "
                            f"{int((~blocked[behind]).sum())} of its {int(shape.sum())} faces have gas behind them")
        return grid

    def _beside_inlet(self, side: int):
        """Index arrays of the cells beside the inlet faces on ``side`` (+1: towards +axis), or None
        where the faces lie on the domain's boundary on that side."""
        a = self.inlet_axis
        faces = np.argwhere(self.inlet)
        faces[:, a] -= side < 0
        n = self.shape[a]
        if self.periodic(a):
            faces[:, a] %= n
        elif (faces[:, a] < 0).any() or (faces[:, a] >= n).any():
            return None
        return tuple(faces.T)

    def inlet_cells(self):
        """Index arrays (i, j, k) of the cells the inlet faces feed (in front of them along
        `inlet_direction`, one per face in the order of ``np.argwhere(inlet)``), or None where the
        faces lie on the far boundary."""
        return self._beside_inlet(self.inlet_direction)

    # ------------------------------------------------------------ geometry
    @property
    def cells(self) -> int:
        return int(np.prod(self.shape))

    @property
    def cell_volume(self) -> float:
        return float(np.prod(self.spacing))

    @property
    def lengths(self) -> tuple[float, float, float]:
        return tuple(n * h for n, h in zip(self.shape, self.spacing))

    def periodic(self, axis: int) -> bool:
        return self.bc[axis][0] == PERIODIC

    def face_shape(self, axis: int) -> tuple[int, int, int]:
        """Shape of the face array normal to ``axis``."""
        s = list(self.shape)
        s[axis] += 0 if self.periodic(axis) else 1
        return tuple(s)

    def face_area(self, axis: int) -> float:
        h = self.spacing
        return float(np.prod([h[b] for b in range(3) if b != axis]))

    def centres(self):
        """Cell-centre coordinates along x, y, z (three 1-D arrays), m."""
        return tuple(o + (np.arange(n) + 0.5) * h for o, n, h in zip(self.origin, self.shape, self.spacing))

    def nodes(self):
        """Cell-corner coordinates along x, y, z (three 1-D arrays), m."""
        return tuple(o + np.arange(n + 1) * h for o, n, h in zip(self.origin, self.shape, self.spacing))

    def face_centres(self, axis: int):
        """Face-centre coordinates of the faces normal to ``axis``."""
        c = list(self.centres())
        n = self.face_shape(axis)[axis]
        c[axis] = self.origin[axis] + np.arange(n) * self.spacing[axis]
        return tuple(c)

    @property
    def inlet_area(self) -> float:
        """Area of the inlet faces, m² (the tuyere tip as the grid resolves it)."""
        return float(self.inlet.sum()) * self.face_area(self.inlet_axis)

    # ------------------------------------------------------------ masks
    def face_status(self, axis: int) -> np.ndarray:
        """Per face: 0 solved, 1 fixed (wall or inlet), 2 outlet (solved, p fixed beyond)."""
        key = ("status", axis)
        if key not in self._cache:
            # in the face axis's contiguous frame (one compiled layout for every axis), then back
            shape = self.face_shape(axis)
            frame = np.zeros((shape[axis],) + tuple(n for a, n in enumerate(shape) if a != axis), np.int8)
            K.face_status(frame, np.ascontiguousarray(np.moveaxis(self.blocked, axis, 0)),
                          self.bc[axis][0], self.bc[axis][1])
            st = np.ascontiguousarray(np.moveaxis(frame, 0, axis))
            if axis == self.inlet_axis:
                st[self.inlet] = 1
            self._cache[key] = st
        return self._cache[key]

    def wall_directions(self) -> np.ndarray:
        """Per cell and direction (-x, +x, -y, +y, -z, +z): a wall lies there, bool (nx, ny, nz, 6)."""
        if "walls" not in self._cache:
            w = np.zeros(self.shape + (6,), bool)
            fluid = ~self.blocked
            for a in range(3):
                lo, hi = self.bc[a]
                for s, end in ((0, lo), (1, hi)):
                    nb = np.roll(self.blocked, 1 if s == 0 else -1, axis=a)
                    wall = nb.copy()
                    edge = [slice(None)] * 3
                    edge[a] = 0 if s == 0 else -1
                    if end != PERIODIC:
                        wall[tuple(edge)] = end == WALL
                    w[..., 2 * a + s] = wall & fluid
            # the inlet faces are not walls for the cell they feed
            fed = self.inlet_cells()
            if fed is not None:
                w[fed + (np.full(len(fed[0]), 2 * self.inlet_axis + (self.inlet_direction < 0)),)] = False
            self._cache["walls"] = w
        return self._cache["walls"]
