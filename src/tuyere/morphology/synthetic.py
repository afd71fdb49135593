"""Synthetic frame sequences with a known void, for tests and the benchmark.

A bed of coloured discs (a jittered triangular packing with pores between
the discs) on a white background, a dark tuyere box ending at the tip, and a
*breathing* void: in frame ``t`` the void is the ellipse ``E0`` scaled about
the tip by ``s_t``, so the voids are nested and the answer of every level is
an ellipse known in closed form (`BreathingVoid.truth`). Particles fly
through the inner part of the void.

``E0`` has semi-axes ``a`` (x) and ``b`` (y) and its centre ``c`` px to the
right of the tip (``c < a``, so the tip is inside and the void wraps around
the tuyere). A point ``p`` lies in the frame-``t`` void when its gauge
``g(p) <= s_t``, with ``d = p - tip`` (y up)::

    (d_x - s c)**2 / a**2 + d_y**2 / b**2 <= s**2
    g = (-B + sqrt(B**2 + A C)) / A,  A = 1 - c**2/a**2,  B = d_x c / a**2,
    C = d_x**2 / a**2 + d_y**2 / b**2.

The depth of the scaled void is ``(c + a) s`` and its height ``2 b s``.

For the void's uncertainty the scales can instead follow a stationary
Gaussian AR(1) process (`AR1Scales`): ``s_t = 1 + A x_t``, ``x_t = phi
x_{t-1} + sqrt(1 - phi**2) e_t`` with unit variance and autocorrelation
``phi**k``, so successive frames are correlated with the integrated
autocorrelation time ``(1 + phi) / (1 - phi)`` frames. A pixel of gauge
``g`` is then white with probability ``P(s >= g)``, and for infinitely many
frames the level "P > L %" is the ellipse scaled by the quantile
``s_L = 1 + A z_{1 - L/100}`` (`AR1Scales.level_scale`): the true mean
boundary, which the block bootstrap's intervals must cover.

A void *lifted* off the mouth by ``lift`` particle diameters keeps the bed in
every pixel within ``lift * 2 r`` of the tuyere's mouth (the segment of the
tip column that the tuyere's face spans), as particles over the mouth close
the projection beneath a raceway; its depth and height stay ``(c + a) s``
and ``2 b s`` while that band stays clear of the void's rightmost point and
of its top and bottom (`BreathingVoid.band_clear`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tuyere.morphology.probability import min_count


@dataclass(frozen=True)
class BreathingVoid:
    """A known breathing void.

    Attributes
    ----------
    width, height : int
        Frame size, px.
    tip : (float, float)
        (col, row) of the tuyere tip.
    a, b, c : float
        Semi-axes and centre offset of ``E0``, px.
    scales : ndarray of shape (N,)
        ``s_t`` of every frame.
    particle_radius : float
        Radius of the bed discs, px.
    tuyere_half_height : float
        px.
    lift_px : float
        Width of the closed band between the mouth and the void, px.
    """

    width: int
    height: int
    tip: tuple[float, float]
    a: float
    b: float
    c: float
    scales: np.ndarray
    particle_radius: float
    tuyere_half_height: float
    lift_px: float = 0.0

    def mouth_distance(self) -> np.ndarray:
        """Distance of every pixel centre from the tuyere's mouth (tip column, within the half height), px."""
        dx = np.arange(self.width, dtype=float)[None, :] - self.tip[0]
        dy = np.arange(self.height, dtype=float)[:, None] - self.tip[1]
        return np.hypot(dx, np.maximum(np.abs(dy) - self.tuyere_half_height, 0.0))

    def band_clear(self) -> bool:
        """The closed band misses the rightmost point and the top and bottom of the smallest void."""
        s = float(np.min(self.scales))
        top = np.hypot(self.c * s, max(self.b * s - self.tuyere_half_height, 0.0))
        return self.lift_px < min((self.c + self.a) * s, top)

    def gauge(self) -> np.ndarray:
        """``g`` of every pixel centre (inf left of the tip outside E0 scaled by anything)."""
        cols = np.arange(self.width, dtype=float)
        rows = np.arange(self.height, dtype=float)
        dx = cols[None, :] - self.tip[0]
        dy = self.tip[1] - rows[:, None]
        A = 1.0 - (self.c / self.a) ** 2
        B = dx * self.c / self.a ** 2
        C = dx ** 2 / self.a ** 2 + dy ** 2 / self.b ** 2
        return (-B + np.sqrt(B * B + A * C)) / A

    def scale_at_level(self, level: float) -> float:
        """The scale of the exact answer at a level.

        A pixel of gauge ``g`` is white in the frames with ``s_t >= g``; at
        "P > L %" it needs ``k = min_count(N, L)`` of them, so the level's
        void is ``E0`` scaled by the k-th largest ``s_t``.
        """
        k = min_count(len(self.scales), level)
        return float(np.sort(self.scales)[::-1][k - 1])

    def truth(self, level: float) -> dict:
        """Depth and height (px) of the void at ``level``."""
        s = self.scale_at_level(level)
        return {"depth_px": (self.c + self.a) * s, "height_px": 2 * self.b * s, "scale": s}


@dataclass(frozen=True)
class AR1Scales:
    """Scales ``s_t = 1 + amplitude x_t`` of a stationary Gaussian AR(1) ``x_t`` of unit variance.

    Attributes
    ----------
    amplitude : float
        Standard deviation of ``s``.
    phi : float
        Lag-one autocorrelation, in [0, 1).
    """

    amplitude: float
    phi: float

    @property
    def tau(self) -> float:
        """Integrated autocorrelation time of ``s``, frames: ``(1 + phi) / (1 - phi)``."""
        return (1.0 + self.phi) / (1.0 - self.phi)

    def sample(self, n_frames: int, rng) -> np.ndarray:
        """``n_frames`` scales, the first drawn from the stationary distribution."""
        e = rng.standard_normal(n_frames)
        x = np.empty(n_frames)
        x[0] = e[0]
        c = np.sqrt(1.0 - self.phi ** 2)
        for t in range(1, n_frames):
            x[t] = self.phi * x[t - 1] + c * e[t]
        return 1.0 + self.amplitude * x

    def level_scale(self, level: float) -> float:
        """The scale of the infinitely-many-frames answer at "P > L %" (0 < L < 100)."""
        from scipy.stats import norm

        return 1.0 + self.amplitude * float(norm.ppf(1.0 - level / 100.0))


def triangular_bed(width, height, radius, *, gap=1.0, jitter=0.5, rng) -> np.ndarray:
    """Disc centres (col, row) of a jittered triangular packing covering the frame."""
    pitch = 2 * radius + gap
    dy = pitch * np.sqrt(3) / 2
    pts = []
    for j, row in enumerate(np.arange(-radius, height + radius, dy)):
        off = 0.5 * pitch * (j % 2)
        cols = np.arange(-radius + off, width + radius, pitch)
        pts.append(np.column_stack([cols, np.full(cols.size, row)]))
    pts = np.concatenate(pts)
    return pts + rng.uniform(-jitter, jitter, pts.shape)


def _paint_discs(image, centres, radius, color):
    h, w = image.shape[:2]
    r = int(np.ceil(radius))
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    for cx, cy in centres:
        ic, ir = int(round(cx)), int(round(cy))
        disc = (xx + ic - cx) ** 2 + (yy + ir - cy) ** 2 <= radius ** 2
        r0, r1 = ir - r, ir + r + 1
        c0, c1 = ic - r, ic + r + 1
        sr0, sc0 = max(r0, 0), max(c0, 0)
        sr1, sc1 = min(r1, h), min(c1, w)
        if sr0 >= sr1 or sc0 >= sc1:
            continue
        sub = disc[sr0 - r0:sr1 - r0, sc0 - c0:sc1 - c0]
        image[sr0:sr1, sc0:sc1][sub] = color


def breathing_void_frames(n_frames=51, *, width=640, height=480, tip=None, a=None, b=None, c=None,
                          amplitude=0.15, particle_radius=8.0, flyers=6, seed=0,
                          void=True, gray=False, lift=0.0, scales=None):
    """A sequence of frames with a known breathing void.

    Parameters
    ----------
    n_frames : int
    width, height : int
        Frame size, px.
    tip : (float, float), optional
        Default (0.15 width, 0.6 height).
    a, b, c : float, optional
        Semi-axes and centre offset of the median ellipse, px; defaults
        0.2 width, 0.22 width and 0.5 a.
    amplitude : float
        ``s_t = 1 + amplitude sin(2 pi t / N + phase)``.
    particle_radius : float
        px.
    flyers : int
        Particles flying inside the void per frame: in its inner 55 %, right
        of the tip, more than 3 radii from the tip and 2.5 radii from the
        tuyere axis (the jet's corridor stays open, as in a raceway).
    seed : int
        Seed of the local generator.
    void : bool
        False gives a bed with no void (scales 0).
    gray : bool
        Return (H, W) uint8 frames instead of RGB.
    lift : float
        Particle diameters of bed kept between the mouth and the void
        (module docstring); 0 leaves the void at the tip.
    scales : array_like of shape (n_frames,), optional
        ``s_t`` given (e.g. `AR1Scales.sample`) instead of the sine; the bed
        is the same as with the sine for the same ``seed``.

    Returns
    -------
    frames : list of ndarray of uint8
    truth : BreathingVoid
    """
    rng = np.random.default_rng(seed)
    tip = tip or (0.15 * width, 0.6 * height)
    a = a or 0.2 * width
    b = b or 0.22 * width
    c = c if c is not None else 0.5 * a
    phase = rng.uniform(0, 2 * np.pi)
    if scales is None:
        scales = 1.0 + amplitude * np.sin(2 * np.pi * np.arange(n_frames) / n_frames + phase)
    else:
        scales = np.asarray(scales, float)
        if scales.shape != (n_frames,) or np.any(scales <= 0):
            raise ValueError(f"scales: {n_frames} positive values expected, got shape {scales.shape}")
    if not void:
        scales = np.zeros(n_frames)
    truth = BreathingVoid(width, height, (float(tip[0]), float(tip[1])), float(a), float(b), float(c),
                          scales, float(particle_radius), float(1.2 * particle_radius),
                          float(2 * lift * particle_radius))
    palette = np.array([[31, 119, 180], [214, 39, 40], [44, 160, 44], [148, 103, 189], [23, 120, 120]], np.uint8)
    bed = np.full((height, width, 3), 255, np.uint8)
    centres = triangular_bed(width, height, particle_radius, rng=rng)
    colour_of = rng.integers(0, len(palette), len(centres))
    for k in range(len(palette)):
        _paint_discs(bed, centres[colour_of == k], particle_radius, palette[k])
    # the tuyere: a dark box from the left edge to the tip
    rows = np.arange(height)
    cols = np.arange(width)
    in_rows = np.abs(rows - tip[1]) <= truth.tuyere_half_height
    bed[np.ix_(in_rows, cols <= tip[0])] = (64, 64, 64)
    g = truth.gauge()
    closed = np.zeros((height, width), bool)
    closed[np.ix_(in_rows, cols <= tip[0])] = True      # the tuyere
    if lift > 0:
        closed |= truth.mouth_distance() <= truth.lift_px
    frames = []
    for s in scales:
        img = bed.copy()
        inside = (g <= s) & ~closed
        img[inside] = 255
        if s > 0 and flyers:
            # flyers in the inner part of the void, right of the tuyere, clear
            # of the tip and of the jet's corridor along the tuyere axis (the
            # blast keeps them open: a band 3 particle radii wide stays void)
            pts = []
            while len(pts) < flyers:
                cc = rng.uniform(tip[0], tip[0] + (c + a) * s)
                rr = rng.uniform(tip[1] - b * s, tip[1] + b * s)
                ri, ci = int(round(rr)), int(round(cc))
                if not (0 <= ri < height and 0 <= ci < width):
                    continue
                clear = (np.hypot(cc - tip[0], rr - tip[1]) > 3 * particle_radius
                         and abs(rr - tip[1]) > 2.5 * particle_radius)
                if clear and g[ri, ci] <= 0.55 * s:
                    pts.append((cc, rr))
            _paint_discs(img, pts, particle_radius, palette[0])
        if gray:
            img = np.floor(0.2989 * img[..., 0] + 0.5870 * img[..., 1] + 0.1140 * img[..., 2] + 0.5).astype(np.uint8)
        frames.append(img)
    return frames, truth
