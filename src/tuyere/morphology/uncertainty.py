"""The void's uncertainty: autocorrelation time, a block bootstrap over frames, stability.

The void at a level is a function of the whole window of frames (the
probability map thresholded at P > L %, opened, filled, picked; paper Eq. 12),
not a mean of per-frame values, and successive frames are correlated. So
its 95 % interval comes from a **circular block bootstrap** (Politis & Romano
1992) over the frames: a replicate draws ``ceil(N / l)`` blocks of ``l``
consecutive frames (wrapping at the end) with replacement, keeps ``N``
frames, recomputes the count map ``sum_t w_t white_t`` (``w_t``: how often
frame ``t`` was drawn) and measures every level's void again by the same
rules (`tuyere.morphology.measure`, compiled in ``_kernels``). The interval
comes from the replicates just outside the central 95 %, their distance from
the estimate scaled by the Bartlett factor below (`percentile_interval`).

**The block length** comes from the integrated autocorrelation time of the
per-frame void area ``a_t``,

    tau = 1 + 2 sum_{k=1}^{M} rho(k),

with Sokal's automatic window (the smallest ``M >= c tau(M)``, c = 5;
A. D. Sokal, "Monte Carlo methods in statistical mechanics: foundations and
new algorithms", Cargese lectures 1996) and Wolff's correction of the bias
that the mean subtraction leaves, ``tau (1 + (2M + 1) / N)`` (U. Wolff,
"Monte Carlo errors with less errors", Comput. Phys. Commun. 156 (2004) 143). ``tau`` is 1 for
independent frames and ``N / tau`` is the number of independent frames.
The block is ``l = round(tau)`` frames (at least 1).

**The Bartlett correction.** Blocks of ``l`` frames carry the correlation only
through the triangular (Bartlett) window ``tau_B(l) = 1 + 2 sum_{k<l}
(1 - k/l) rho(k)``: the block bootstrap variance is low by about ``G / l``,
``G = sum_k |k| rho(k)`` (Kunsch, Ann. Statist. 17 (1989) 1217; Politis &
White, Econometric Rev. 23 (2004) 53). So the replicates' spread about the estimate is scaled by
``g = sqrt(tau / tau_B(l))`` (at least 1), both from the area's
autocorrelation: ``[x - g (x - q_2.5), x + g (q_97.5 - x)]``. On AR(1)
sequences with tau = 3 (docs/morphology.md) the coverage of 201 frames is
0.935 with it and 0.86 without; at 401 frames it is the nominal 0.95.

**The method's own error.** The bootstrap covers how the frames sample the
void's breathing, not what the method itself decides. That is estimated per
frame set from the method's own choices, each a range of the correction
(truth - value) taken as a uniform error:

- the threshold: the frames binarised again at the ends of their Otsu level's
  bootstrap (`tuyere.morphology.binarize.threshold_range`), ``+-max |x' - x|``;
- the colour weights: colour frames binarised with BT.709's weights (those of
  scikit-image's ``rgb2gray``) instead of BT.601's, ``+-|x' - x|``;
- the pixels: each end of a depth or a height lies within half a pixel of
  the edge reported, ``[-S/2, +S/2]``, and an end that only the opening
  disc's rounded rim reaches may be a pore beside the void (a digital disc's
  outermost row is one pixel, so any white pixel of the bed beside an end
  joins it): the range of that end reaches inward to the end of the void
  opened by the disc's bounding square, whose flat sides hold no pore
  narrower than a particle (`void_quantisation`); the area's outline alike.

The sum of these independent uniform errors has the mean ``mu = sum (lo +
hi) / 2`` and the variance ``sigma**2 = sum (hi - lo)**2 / 12``; the
method's 95 % interval is ``x + mu -+ 1.96 sigma`` (`method_interval`: near
normal for several parts, and above the 95 % of a single uniform when one
dominates; JCGM 100:2008, G.2). The sampling and the method's error are
independent, so their variances add (JCGM 100:2008, 5.1.2): the combined
interval is ``x + mu -+ sqrt((1.96 sigma)**2 + d**2)``, ``d`` the sampling
interval's distance from ``x`` on that side (`combined_interval`). The value
reported stays the method's own; ``mu`` moves the interval, not the value.

**Dynamic stability.** For a run, the void is also measured in windows as
long as the analysis window (the same number of frames) that start at every
earlier snapshot. Two such windows of a stationary void differ by the noise
of both, sqrt(2) that of one, so a window agrees with the analysis window
when its depth and height lie in the intervals widened by sqrt(2) about the
value (`two_window_band`). The void is stable from the earliest start ``t``
such that every window starting at ``t`` or later agrees (`stable_from`). A
window's P > 50 % void is that of the majority of its frames, so the start
can precede the end of a transient by up to half a window.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from tuyere.morphology import _kernels
from tuyere.morphology.measure import VOID_RULES, disc_half_widths, open_rows

#: Replicates of the bootstrap: the 2.5 % and 97.5 % replicates then carry a Monte Carlo error of
#: about 0.12 standard deviations of the statistic, a few percent of the interval's half width.
DEFAULT_REPLICATES = 500
#: Seed of the bootstrap's generator (`numpy.random.default_rng`): results are reproducible.
BOOTSTRAP_SEED = 18
#: Sokal's window constant c.
SOKAL_C = 5.0
#: The interval's confidence.
CONFIDENCE = 0.95
#: The normal quantile of a two-sided 95 %: the method's interval is its mean +- Z95 standard deviations.
Z95 = 1.959963984540054
#: The quantities that get intervals (`tuyere.morphology.analysis.LevelResult.ci95`).
KEYS = ("depth_mm", "height_mm", "area_mm2", "h_over_d")


def autocorrelation(x) -> np.ndarray:
    """Normalised autocorrelation ``rho(k)``, k = 0 .. N-1, of a series (its mean removed).

    ``rho(k) = sum_t (x_t - m)(x_{t+k} - m) / sum_t (x_t - m)**2`` (the biased
    estimator, by FFT); a constant series gives ``rho = (1, 0, 0, ...)``.
    """
    x = np.asarray(x, float)
    n = x.size
    d = x - x.mean()
    var = float(np.dot(d, d))
    out = np.zeros(n)
    if n == 0:
        return out
    out[0] = 1.0
    if var <= 0.0 or n < 2:
        return out
    f = np.fft.rfft(d, 2 * n)
    return np.fft.irfft(f * np.conj(f), 2 * n)[:n] / var


def autocorrelation_time(x, *, c: float = SOKAL_C) -> tuple[float, int]:
    """Integrated autocorrelation time of a series, in samples, and its window.

    ``tau = 1 + 2 sum_{k=1}^{M} rho(k)`` with the smallest ``M`` such that
    ``M >= c tau(M)`` (Sokal), corrected by ``(1 + (2M + 1) / N)`` (Wolff
    2004), at least 1.

    Parameters
    ----------
    x : array_like of shape (N,)
    c : float
        Sokal's window constant.

    Returns
    -------
    tau : float
        1 for independent samples; ``N / tau`` is the number of independent samples.
    window : int
        ``M`` (0 for a constant series or fewer than 3 samples).

    Examples
    --------
    An AR(1) series ``x_t = phi x_{t-1} + e_t`` has ``tau = (1 + phi) / (1 - phi)``:

    >>> rng = np.random.default_rng(0)
    >>> x = np.zeros(20000)
    >>> for t in range(1, x.size): x[t] = 0.5 * x[t - 1] + rng.standard_normal()
    >>> tau, window = autocorrelation_time(x)      # within its standard error, about 0.2 here
    >>> abs(tau - 3.0) < 0.4, window
    (True, 16)
    """
    x = np.asarray(x, float)
    n = x.size
    rho = autocorrelation(x)
    if n < 3 or rho[1:].size == 0 or not np.any(rho[1:]):
        return 1.0, 0
    taus = 2.0 * np.cumsum(rho) - 1.0          # taus[M] = 1 + 2 sum_{k=1}^{M} rho(k)
    ok = np.flatnonzero(np.arange(n) >= c * taus)
    ok = ok[ok >= 1]
    m = int(ok[0]) if ok.size else n - 1
    tau = taus[m] * (1.0 + (2 * m + 1) / n)
    return max(1.0, float(tau)), m


def block_length(tau: float, n_frames: int) -> int:
    """Frames per bootstrap block: ``round(tau)``, between 1 and ``n_frames``."""
    return int(min(max(1, round(tau)), max(1, n_frames)))


def bartlett_scale(rho, block: int, tau: float) -> float:
    """``g = sqrt(tau / tau_B(l))``, at least 1: what blocks of ``l`` frames miss of the variance.

    ``tau_B(l) = 1 + 2 sum_{k=1}^{l-1} (1 - k / l) rho(k)``.
    """
    rho = np.asarray(rho, float)
    k = np.arange(1, min(block, rho.size))
    tau_b = 1.0 + 2.0 * float(np.sum((1.0 - k / block) * rho[k]))
    if tau_b <= 0.0:
        return 1.0
    return max(1.0, math.sqrt(tau / tau_b))


def block_weights(n_frames: int, block: int, replicates: int, rng) -> np.ndarray:
    """Circular block bootstrap: how often each frame is drawn, per replicate.

    Each replicate draws ``ceil(N / l)`` block starts uniformly in 0 .. N-1,
    takes ``l`` consecutive frames from each (frame indices modulo N) and
    keeps the first N.

    Returns
    -------
    weights : ndarray of int32, shape (replicates, N)
        Each row sums to N.
    """
    n, b = int(n_frames), int(replicates)
    if n < 1 or b < 1:
        return np.zeros((max(b, 0), max(n, 0)), np.int32)
    block = int(min(max(1, block), n))
    per = -(-n // block)
    starts = rng.integers(0, n, size=(b, per))
    idx = ((starts[:, :, None] + np.arange(block)).reshape(b, -1)[:, :n]) % n
    weights = np.zeros((b, n), np.int32)
    np.add.at(weights, (np.repeat(np.arange(b), n), idx.ravel()), 1)
    return weights


def percentile_interval(values, estimate: float, *, scale: float = 1.0, floor: float = -math.inf,
                        confidence: float = CONFIDENCE) -> tuple[float, float] | None:
    """The replicates' central percentiles, their distances from ``estimate`` scaled by ``scale``.

    ``[max(floor, x - g (x - q_lo)), x + g (q_hi - x)]`` with ``q_lo``,
    ``q_hi`` the replicates just outside the central ``confidence`` (numpy's
    'lower' and 'higher' quantiles of ``(1 -+ confidence) / 2``: a statistic
    of pixels is discrete, and the outer neighbours keep the interval from
    falling short); ``floor`` is the quantity's least value (0 for a size).
    None when a replicate or the estimate is not finite.
    """
    v = np.asarray(values, float)
    if v.size == 0 or not np.all(np.isfinite(v)) or estimate is None or not math.isfinite(estimate):
        return None
    lo = np.quantile(v, (1 - confidence) / 2, method="lower")
    hi = np.quantile(v, (1 + confidence) / 2, method="higher")
    x = float(estimate)
    return max(floor, x - scale * (x - float(lo))), x + scale * (float(hi) - x)


def _rule_args(tip, origin, pore_radius: float, seed_radius: float, rule: str):
    if rule not in VOID_RULES:
        raise ValueError(f"rule {rule!r}: one of {VOID_RULES} expected")
    seed = float(seed_radius)
    return (int(origin[0]), int(origin[1]), float(tip[0]), float(tip[1]), seed, seed ** 2, rule == "mouth",
            disc_half_widths(pore_radius) if pore_radius >= 1 else np.zeros(1, np.int32), pore_radius >= 1)


def level_sizes(counts, thresholds, *, origin, tip, pore_radius: float, seed_radius: float,
                rule: str = "mouth") -> np.ndarray:
    """Pixel statistics of the void of ``counts >= k`` for each threshold, in a crop of the image.

    Parameters
    ----------
    counts : ndarray of int, shape (h, w)
        White frames per pixel in the crop.
    thresholds : sequence of int
        Smallest count of each level (`tuyere.morphology.probability.min_count`).
    origin : (int, int)
        (row, col) of the crop's top-left pixel in the image.
    tip : (float, float)
        (col, row) of the tip in the image, px.
    pore_radius, seed_radius, rule
        As `tuyere.morphology.measure.void_region`.

    Returns
    -------
    stats : ndarray of int64, shape (L, 4)
        (pixels, max col, min row, max row) of each level's void, image
        coordinates (`sizes_mm` makes lengths of them); pixels 0 when empty.
        The crop must hold the void with a margin of two opening radii
        (`tuyere.morphology.analysis.analyse` crops so).
    """
    row0, col0, tc, tr, seed, seed2, mouth, hw, do_open = _rule_args(tip, origin, pore_radius, seed_radius, rule)
    counts = np.asarray(counts)
    if counts.size == 0:
        return np.zeros((len(thresholds), 4), np.int64)
    # int16 where the counts fit (below 32768 frames), the dtype of `replicate_sizes` and `open_counts`: one
    # compiled specialisation of the opening and the sizes serves all three
    counts = np.ascontiguousarray(counts, dtype=np.int16 if counts.max() < 2 ** 15 else np.int32)
    th = np.asarray(thresholds, np.int64)
    out = np.zeros((th.size, 4), np.int64)
    opened = np.empty_like(counts)
    if do_open:
        _kernels.grey_open_disc(counts, hw, opened)
    else:
        opened[:] = counts
    _kernels.level_void_sizes(opened, th, row0, col0, tc, tr, seed, seed2, mouth, out)
    return out


def replicate_sizes(white, weights, thresholds, *, origin, tip, pore_radius: float, seed_radius: float,
                    rule: str = "mouth", workers: int = 1) -> np.ndarray:
    """`level_sizes` of every replicate's count map ``weights[b] @ white``, on threads.

    Parameters
    ----------
    white : ndarray of bool, shape (N, h, w)
        The frames' white masks in the crop.
    weights : ndarray of int, shape (B, N)
        `block_weights`.
    thresholds, origin, tip, pore_radius, seed_radius, rule
        As `level_sizes`.
    workers : int
        Threads (the kernel releases the GIL).

    Returns
    -------
    stats : ndarray of int64, shape (B, L, 4)
    """
    row0, col0, tc, tr, seed, seed2, mouth, hw, do_open = _rule_args(tip, origin, pore_radius, seed_radius, rule)
    white = np.ascontiguousarray(white, dtype=bool).view(np.uint8)
    weights = np.ascontiguousarray(weights, dtype=np.int32)
    if white.shape[0] >= 2 ** 15:
        raise ValueError(f"{white.shape[0]} frames: the replicate counts are int16, fewer than 32768 frames expected")
    th = np.asarray(thresholds, np.int64)
    out = np.zeros((weights.shape[0], th.size, 4), np.int64)
    if white.size == 0 or weights.shape[0] == 0:
        return out
    chunks = np.array_split(np.arange(weights.shape[0]), max(1, min(int(workers), weights.shape[0])))

    def run(idx):
        res = np.zeros((idx.size, th.size, 4), np.int64)
        _kernels.bootstrap_void_sizes(white, weights[idx], th, hw, do_open, row0, col0, tc, tr, seed, seed2,
                                      mouth, res)
        out[idx] = res

    with ThreadPoolExecutor(max_workers=len(chunks)) as pool:
        list(pool.map(run, chunks))
    return out


def sizes_mm(stats, *, tip, mm_per_px: float) -> dict:
    """Depth, height, area and H/D (arrays) from `level_sizes` statistics, as `measure_region`.

    ``depth = max(0, (max col + 0.5 - tip col) S)``, ``height = (max row -
    min row + 1) S``, ``area = pixels S**2``, ``h_over_d = height / depth``
    (NaN where the depth is 0); all 0 for an empty void.
    """
    st = np.asarray(stats)
    s = float(mm_per_px)
    empty = st[..., 0] == 0
    depth = np.where(empty, 0.0, np.maximum(0.0, (st[..., 1] + 0.5 - float(tip[0])) * s))
    height = np.where(empty, 0.0, (st[..., 3] - st[..., 2] + 1).astype(float) * s)
    area = st[..., 0].astype(float) * s * s
    with np.errstate(divide="ignore", invalid="ignore"):
        hd = np.where(depth > 0, height / np.where(depth > 0, depth, 1.0), np.nan)
    return {"depth_mm": depth, "height_mm": height, "area_mm2": area, "h_over_d": hd}


def two_window_band(estimate: float, interval) -> tuple[float, float] | None:
    """``[x - sqrt(2) (x - lo), x + sqrt(2) (hi - x)]``: where a second window of the same length falls."""
    if interval is None or estimate is None:
        return None
    r = math.sqrt(2.0)
    return estimate - r * (estimate - interval[0]), estimate + r * (interval[1] - estimate)


def stable_from(starts, depth, height, depth_ci, height_ci):
    """The earliest start from which every later start's depth and height lie in their bands.

    Parameters
    ----------
    starts : sequence of float
        Window starts, increasing; the last is the analysis window's own.
    depth, height : sequence of float
        The void measured in the window at each start.
    depth_ci, height_ci : (float, float)
        The bands (`two_window_band`).

    Returns
    -------
    float or None
        None when the last start itself falls outside (or no intervals).

    Examples
    --------
    >>> stable_from([0.0, 0.5, 1.0], [10, 19, 20], [5, 9, 10], (18, 22), (9, 11))
    0.5
    """
    if depth_ci is None or height_ci is None or len(starts) == 0:
        return None
    first = None
    for t, d, h in zip(reversed(list(starts)), reversed(list(depth)), reversed(list(height))):
        if depth_ci[0] <= d <= depth_ci[1] and height_ci[0] <= h <= height_ci[1]:
            first = float(t)
        else:
            break
    return first


# ---------------------------------------------------------------- the method's own error


def square_opening(mask, radius: float) -> np.ndarray:
    """Opening of a mask by the square of side ``2 floor(radius) + 1``: the bounding square of the opening disc.

    The image edge as in `tuyere.morphology.measure.open_disc`; a radius below
    1 px returns the mask.
    """
    rad = int(math.floor(radius))
    if rad < 1:
        return np.array(mask, dtype=bool)
    return open_rows(mask, np.full(2 * rad + 1, rad, np.int32))


def void_quantisation(void, *, tip, pore_radius: float, mm_per_px: float) -> dict:
    """The pixel part of the method's error of a void: ranges of the correction, mm (or mm2, or none for H/D).

    Depth: the tip end ``[-S/2, S/2]`` and the far end ``[-(r + 1/2) S, S/2]``;
    height: the top and the bottom ends alike; ``r`` (px) is how far that end
    of the void withdraws when the void is opened by the disc's bounding
    square (`square_opening`); the whole extent when nothing is left. Area:
    the outline, ``[-(B/2 S**2 + A - A_sq), B/2 S**2]``, with ``B`` the void's
    boundary pixels (those with a 4-neighbour outside) and ``A_sq`` the area
    the square keeps. H/D: the depth's and the height's ranges, carried
    linearly (``d(H/D) = dH / D - H dD / D**2``). Empty lists for an empty
    void; no H/D where the depth is 0.

    Parameters
    ----------
    void : ndarray of bool, shape (H, W)
    tip : (float, float)
        (col, row), px.
    pore_radius : float
        Radius of the opening disc, px.
    mm_per_px : float

    Returns
    -------
    dict of str -> list of [lo, hi]
    """
    s = float(mm_per_px)
    half = [-0.5 * s, 0.5 * s]
    out = {k: [] for k in KEYS}
    rows, cols = np.flatnonzero(void.any(axis=1)), np.flatnonzero(void.any(axis=0))
    if rows.size == 0:
        out["h_over_d"] = None
        return out
    margin = int(math.floor(pore_radius)) + 1
    h, w = void.shape
    r0, r1 = max(0, rows[0] - margin), min(h, rows[-1] + margin + 1)
    c0, c1 = max(0, cols[0] - margin), min(w, cols[-1] + margin + 1)
    sub = np.ascontiguousarray(void[r0:r1, c0:c1])
    sq = square_opening(sub, pore_radius)
    top, bottom, right = rows[0], rows[-1], cols[-1]
    depth = max(0.0, (right + 0.5 - float(tip[0])) * s)
    height = (bottom - top + 1) * s
    if sq.any():
        sq_rows, sq_cols = np.flatnonzero(sq.any(axis=1)) + r0, np.flatnonzero(sq.any(axis=0)) + c0
        inward = {"top": (sq_rows[0] - top) * s, "bottom": (bottom - sq_rows[-1]) * s,
                  "right": (right - sq_cols[-1]) * s}
    else:
        inward = {"top": height / 2, "bottom": height / 2, "right": depth}
    out["depth_mm"] = [half, [-(0.5 * s + min(inward["right"], depth)), 0.5 * s]]
    out["height_mm"] = [[-(0.5 * s + inward["top"]), 0.5 * s], [-(0.5 * s + inward["bottom"]), 0.5 * s]]
    inner = np.zeros_like(sub)
    inner[1:-1, 1:-1] = sub[1:-1, 1:-1] & sub[:-2, 1:-1] & sub[2:, 1:-1] & sub[1:-1, :-2] & sub[1:-1, 2:]
    boundary = np.count_nonzero(sub & ~inner)
    band = 0.5 * boundary * s * s
    out["area_mm2"] = [[-(band + np.count_nonzero(sub & ~sq) * s * s), band]]
    if depth > 0:
        hd = height / depth
        out["h_over_d"] = ([[lo / depth, hi / depth] for lo, hi in out["height_mm"]]
                           + [[-hi * hd / depth, -lo * hd / depth] for lo, hi in out["depth_mm"]])
    else:
        out["h_over_d"] = None
    return out


def rectangular_sum(ranges) -> tuple[float, float]:
    """Mean and standard deviation of a sum of independent errors, each uniform on its ``[lo, hi]``.

    ``mu = sum (lo + hi) / 2``, ``sigma**2 = sum (hi - lo)**2 / 12``.
    """
    r = np.asarray(list(ranges), float).reshape(-1, 2)
    return float(np.sum(r.mean(axis=1))), float(math.sqrt(np.sum((r[:, 1] - r[:, 0]) ** 2) / 12.0))


def method_interval(estimate, ranges, *, floor: float = 0.0, z: float = Z95) -> tuple[float, float] | None:
    """The method's 95 % interval of a value: ``[x + mu - z sigma, x + mu + z sigma]`` (`rectangular_sum`).

    Widened where needed to hold the value ``x`` itself; the low end not
    below ``floor``. None when the value or a range is missing or not finite.
    """
    if estimate is None or ranges is None or not math.isfinite(float(estimate)):
        return None
    r = np.asarray(list(ranges), float).reshape(-1, 2)
    if not np.all(np.isfinite(r)):
        return None
    mu, sigma = rectangular_sum(r)
    x = float(estimate)
    return max(floor, min(x, x + mu - z * sigma)), max(x, x + mu + z * sigma)


def combined_interval(estimate, sampling, shift, std, *, floor: float = 0.0,
                      z: float = Z95) -> tuple[float, float] | None:
    """The 95 % interval of the sampling and the method's error together.

    The two errors are independent, so their variances add: about the value
    corrected by the method's mean error, ``x + mu``, each side reaches
    ``sqrt((z sigma)**2 + d**2)``, ``d`` the sampling interval's distance
    from ``x`` on that side (1.96 of its standard deviations there) and
    ``sigma`` the method's standard deviation (`rectangular_sum`); widened
    where needed to hold ``x``, the low end not below ``floor``. None when
    either part is missing.
    """
    if sampling is None or shift is None or std is None or estimate is None or not math.isfinite(float(estimate)):
        return None
    x = float(estimate)
    m = z * float(std)
    lo = x + shift - math.hypot(m, max(0.0, x - sampling[0]))
    hi = x + shift + math.hypot(m, max(0.0, sampling[1] - x))
    return max(floor, min(x, lo)), max(x, hi)


def method_error(estimate: dict, alternatives: dict, pixels: dict) -> dict:
    """The method's own error of one level's sizes, part by part.

    Parameters
    ----------
    estimate : dict of str -> float or None
        The level's ``depth_mm``, ``height_mm``, ``area_mm2``, ``h_over_d``.
    alternatives : dict of str -> dict
        The same sizes with the frames binarised as the method's choices
        allow (`tuyere.morphology.binarize.binarize_variants`):
        ``threshold_low``, ``threshold_high`` and ``colour_weights``.
    pixels : dict
        `void_quantisation` of the level's void.

    Returns
    -------
    dict of str -> dict or None
        Per quantity: ``threshold`` ``[-a, a]`` with ``a = max |x' - x|`` over
        the threshold's two variants, ``colour_weights`` ``[-a, a]`` with
        ``a = |x' - x|``, ``pixels`` (the list of `void_quantisation`),
        ``shift`` and ``std`` (`rectangular_sum` of them all) and ``ci95``
        (`method_interval`); None where the value, or a variant's, is not
        defined (H/D of a void without depth).
    """
    out = {}
    for key in KEYS:
        x = estimate.get(key)
        px = pixels.get(key)
        alt = {name: sizes.get(key) for name, sizes in alternatives.items()}
        if x is None or px is None or not math.isfinite(float(x)) or any(
                v is None or not math.isfinite(float(v)) for v in alt.values()):
            out[key] = None
            continue
        x = float(x)
        a_t = max([abs(float(alt[n]) - x) for n in ("threshold_low", "threshold_high") if n in alt] or [0.0])
        a_c = abs(float(alt["colour_weights"]) - x) if "colour_weights" in alt else 0.0
        ranges = [[-a_t, a_t], [-a_c, a_c]] + [list(r) for r in px]
        mu, sigma = rectangular_sum(ranges)
        out[key] = {"threshold": [-a_t or 0.0, a_t], "colour_weights": [-a_c or 0.0, a_c],
                    "pixels": [list(r) for r in px],
                    "shift": mu, "std": sigma, "ci95": method_interval(x, ranges)}
    return out
