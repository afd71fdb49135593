"""Compiled kernels of the morphology pipeline (numba, no GIL).

Private: the public, documented functions live in `render`, `binarize` and
`measure`. Every kernel releases the GIL so that frames can be processed on
threads.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

_JIT = dict(nogil=True, cache=True, fastmath=False)


@nb.njit(**_JIT)
def draw_discs(image, cols, rows, radii, colors):
    """Paint filled discs onto ``image`` (H, W, 3) uint8, in the given order.

    A pixel (r, c) is painted when its centre lies within the disc:
    ``(c - col)**2 + (r - row)**2 <= radius**2`` (pixel centres at integer
    coordinates). ``colors`` is (N, 3) uint8.
    """
    h, w = image.shape[0], image.shape[1]
    for k in range(cols.shape[0]):
        cc, rr, rad = cols[k], rows[k], radii[k]
        r2 = rad * rad
        r0 = max(0, int(math.ceil(rr - rad)))
        r1 = min(h - 1, int(math.floor(rr + rad)))
        for r in range(r0, r1 + 1):
            dy = r - rr
            rem = r2 - dy * dy
            if rem < 0.0:
                continue
            half = math.sqrt(rem)
            c0 = max(0, int(math.ceil(cc - half)))
            c1 = min(w - 1, int(math.floor(cc + half)))
            for c in range(c0, c1 + 1):
                image[r, c, 0] = colors[k, 0]
                image[r, c, 1] = colors[k, 1]
                image[r, c, 2] = colors[k, 2]


@nb.njit(**_JIT)
def gray_and_histogram_u8(rgb, wr, wg, wb, gray, hist):
    """Luma of a uint8 RGB image, rounded half away from zero (as MATLAB).

    Writes ``gray`` (H, W) uint8 and accumulates its 256-bin histogram.
    """
    h, w = gray.shape
    for r in range(h):
        for c in range(w):
            v = wr * rgb[r, c, 0] + wg * rgb[r, c, 1] + wb * rgb[r, c, 2]
            g = int(math.floor(v + 0.5))
            if g > 255:
                g = 255
            gray[r, c] = g
            hist[g] += 1


@nb.njit(**_JIT)
def histogram_u8(gray, hist):
    h, w = gray.shape
    for r in range(h):
        for c in range(w):
            hist[gray[r, c]] += 1


@nb.njit(**_JIT)
def _row_white_runs(mask, out, cap):
    """For each pixel, 1 + the largest ``k`` such that pixels ``c-k .. c+k`` of its row are all white.

    0 for a black pixel; pixels beyond the image edge count as white; the
    value saturates at ``cap``, more than any half width it is compared with
    (255 in a uint8 ``out`` for discs below 254 px, else int32: `erode_disc`).
    """
    h, w = mask.shape
    big = 1 << 30
    left = np.empty(w, np.int64)
    for r in range(h):
        line = mask[r]
        dst = out[r]
        # distance to the nearest black pixel on the left, then on the right (inclusive)
        last = -big
        for c in range(w):
            if not line[c]:
                last = c
            left[c] = c - last - 1
        last = big
        for c in range(w - 1, -1, -1):
            if not line[c]:
                last = c
                dst[c] = 0
            else:
                d = min(left[c], last - c - 1)
                dst[c] = min(d + 1, cap)


@nb.njit(**_JIT)
def _disc_hits(runs, half_widths, out, want_all):
    """Row-offset sweep shared by erosion and dilation.

    ``ok[r, c] = all over k of runs[r + k, c] > half_widths[k + R]`` (rows
    beyond the image skipped; ``runs`` from `_row_white_runs`, uint8). Written
    k-outer so that the inner loop runs along contiguous rows.
    ``out = ok`` if ``want_all`` else ``not ok``.
    """
    h, w = runs.shape
    rad = (half_widths.shape[0] - 1) // 2
    ok = np.ones((h, w), dtype=np.bool_)
    for k in range(-rad, rad + 1):
        need = runs.dtype.type(half_widths[k + rad])
        r0 = max(0, -k)
        r1 = min(h, h - k)
        for r in range(r0, r1):
            src = runs[r + k]
            dst = ok[r]
            for c in range(w):
                dst[c] = dst[c] & (src[c] > need)
    for r in range(h):
        for c in range(w):
            out[r, c] = ok[r, c] if want_all else not ok[r, c]


@nb.njit(**_JIT)
def erode_disc(mask, half_widths, runs, cap, out):
    """Binary erosion of ``mask`` by the disc whose row ``dy`` spans ``±half_widths[dy + R]``.

    Pixels outside the image count as white (a region that leaves the view
    is not eroded from the image edge). ``out`` is (H, W) bool; ``runs`` an
    (H, W) work array, uint8 for discs below 254 px (a quarter of the memory
    traffic of int32) with ``cap`` 255, else int32 with a cap above any width.
    """
    _row_white_runs(mask, runs, cap)
    _disc_hits(runs, half_widths, out, True)


@nb.njit(**_JIT)
def dilate_disc(mask, half_widths, runs, cap, out):
    """Binary dilation of ``mask`` by the same (symmetric) disc; outside = black (``runs`` as `erode_disc`)."""
    h, w = mask.shape
    # dilation(A) = not erosion(not A), where outside(not A) = white = not outside(A)
    inv = np.empty((h, w), dtype=np.bool_)
    for r in range(h):
        for c in range(w):
            inv[r, c] = not mask[r, c]
    _row_white_runs(inv, runs, cap)
    _disc_hits(runs, half_widths, out, False)


@nb.njit(**_JIT)
def ray_reach(mask, col0, row0, cos_t, sin_t, step, min_reach):
    """Farthest distance (px) along each ray from (col0, row0) that lands in ``mask``.

    Rays are sampled every ``step`` px (nearest pixel) until they leave the
    image; NaN where a ray meets no pixel of ``mask`` farther than
    ``min_reach`` (a ray into the tuyere meets only the tip's own pixel). ``sin_t`` is the
    upward component (row decreases upward).
    """
    h, w = mask.shape
    n = cos_t.shape[0]
    out = np.full(n, np.nan)
    for k in range(n):
        t = 0.0
        best = -1.0
        while True:
            c = col0 + t * cos_t[k]
            r = row0 - t * sin_t[k]
            ci = int(math.floor(c + 0.5))
            ri = int(math.floor(r + 0.5))
            if ci < 0 or ci >= w or ri < 0 or ri >= h:
                break
            if mask[ri, ci]:
                best = t
            t += step
        if best >= min_reach:
            out[k] = best
    return out


@nb.njit(**_JIT)
def flood(mask, seed_rows, seed_cols, eight):
    """Pixels of ``mask`` connected to any seed (4- or 8-connected), by a stack fill.

    Seeds outside ``mask`` are ignored. Returns (H, W) bool.
    """
    h, w = mask.shape
    seen = np.zeros((h, w), dtype=np.bool_)
    stack = np.empty(h * w, dtype=np.int64)
    top = 0
    for i in range(seed_rows.shape[0]):
        r, c = seed_rows[i], seed_cols[i]
        if mask[r, c] and not seen[r, c]:
            seen[r, c] = True
            stack[top] = r * w + c
            top += 1
    while top > 0:
        top -= 1
        p = stack[top]
        r = p // w
        c = p - r * w
        for dr in range(-1, 2):
            rr = r + dr
            if rr < 0 or rr >= h:
                continue
            for dc in range(-1, 2):
                if dr == 0 and dc == 0:
                    continue
                if not eight and dr != 0 and dc != 0:
                    continue
                cc = c + dc
                if cc < 0 or cc >= w:
                    continue
                if mask[rr, cc] and not seen[rr, cc]:
                    seen[rr, cc] = True
                    stack[top] = rr * w + cc
                    top += 1
    return seen



@nb.njit(**_JIT)
def _grey_erode(src, half_widths, out):
    """``out[r, c]`` = min of ``src`` over the disc at (r, c), pixels beyond the image skipped.

    The disc's row ``dy`` spans ``|dx| <= half_widths[dy + R]``. Row minima
    for every half width ``hh`` come from ``hh - 1`` by one step left and
    right; the disc's minimum is then the minimum over its rows. Outside
    the image counts as +inf: white at every level, as in `erode_disc`.
    """
    h, w = src.shape
    rad = (half_widths.shape[0] - 1) // 2
    widest = 0
    for k in range(half_widths.shape[0]):
        widest = max(widest, half_widths[k])
    rows = np.empty((widest + 1, h, w), dtype=src.dtype)
    rows[0] = src
    for hh in range(1, widest + 1):
        for r in range(h):
            p = rows[hh - 1, r]
            q = rows[hh, r]
            if w == 1:
                q[0] = p[0]
                continue
            q[0] = min(p[0], p[1])
            q[w - 1] = min(p[w - 2], p[w - 1])
            for c in range(1, w - 1):
                q[c] = min(min(p[c - 1], p[c]), p[c + 1])
    out[:] = src
    for k in range(-rad, rad + 1):
        hk = rows[half_widths[k + rad]]
        for r in range(max(0, -k), min(h, h - k)):
            a = hk[r + k]
            d = out[r]
            for c in range(w):
                d[c] = min(d[c], a[c])


@nb.njit(**_JIT)
def _grey_dilate(src, half_widths, out):
    """`_grey_erode` with the maximum; outside the image counts as -inf (black, as in `dilate_disc`)."""
    h, w = src.shape
    rad = (half_widths.shape[0] - 1) // 2
    widest = 0
    for k in range(half_widths.shape[0]):
        widest = max(widest, half_widths[k])
    rows = np.empty((widest + 1, h, w), dtype=src.dtype)
    rows[0] = src
    for hh in range(1, widest + 1):
        for r in range(h):
            p = rows[hh - 1, r]
            q = rows[hh, r]
            if w == 1:
                q[0] = p[0]
                continue
            q[0] = max(p[0], p[1])
            q[w - 1] = max(p[w - 2], p[w - 1])
            for c in range(1, w - 1):
                q[c] = max(max(p[c - 1], p[c]), p[c + 1])
    out[:] = src
    for k in range(-rad, rad + 1):
        hk = rows[half_widths[k + rad]]
        for r in range(max(0, -k), min(h, h - k)):
            a = hk[r + k]
            d = out[r]
            for c in range(w):
                d[c] = max(d[c], a[c])


@nb.njit(**_JIT)
def grey_open_disc(counts, half_widths, out):
    """Grey opening of ``counts`` by the disc: ``counts >= k`` opened = ``out >= k`` for every k >= 1.

    A flat opening commutes with thresholds, so this is `erode_disc` then
    `dilate_disc` of every level's mask at once (outside the image white for
    the erosion, black for the dilation, as there).
    """
    eroded = np.empty_like(counts)
    _grey_erode(counts, half_widths, eroded)
    _grey_dilate(eroded, half_widths, out)


@nb.njit(**_JIT)
def _find(parent, i):
    root = i
    while parent[root] != root:
        root = parent[root]
    while parent[i] != root:       # path compression
        nxt = parent[i]
        parent[i] = root
        i = nxt
    return root


@nb.njit(**_JIT)
def _union(parent, a, b):
    ra = _find(parent, a)
    rb = _find(parent, b)
    if ra != rb:
        if ra < rb:
            parent[rb] = ra
        else:
            parent[ra] = rb


@nb.njit(**_JIT)
def _run_gap2(r, a, b, row0, col0, tip_col, tip_row):
    """Smallest squared distance from the tip to the pixel centres of row ``r``, cols ``a..b`` (crop)."""
    dy = float(r + row0) - tip_row
    best = np.inf
    fl = int(math.floor(tip_col)) - col0
    for c in (a, b, fl, fl + 1):
        if a <= c <= b:
            dx = float(c + col0) - tip_col
            d2 = dx * dx + dy * dy
            if d2 < best:
                best = d2
    return best


@nb.njit(**_JIT)
def _label_runs(mask, fill, start, end, row, white, parent, first, border):
    """Row runs of ``mask`` and their components; returns the number of runs.

    Runs alternate in colour along a row. White runs of adjacent rows are
    joined 8-connected, black runs 4-connected (union-find; a component's
    root is its first run in raster order, as `scipy.ndimage.label` numbers
    components). ``border[root]`` marks the black components that reach the
    image edge; with ``fill`` every other black component is a hole, filled:
    it joins the white runs on either side of each of its runs (the
    component that encloses it and the islands inside it).
    """
    h, w = mask.shape
    n = 0
    for r in range(h):
        first[r] = n
        line = mask[r]
        c = 0
        while c < w:
            colour = line[c]
            c0 = c
            while c < w and line[c] == colour:
                c += 1
            start[n] = c0
            end[n] = c - 1
            row[n] = r
            white[n] = colour
            parent[n] = n
            n += 1
    first[h] = n
    for r in range(1, h):
        p = first[r - 1]
        for i in range(first[r], first[r + 1]):
            while p < first[r] and end[p] < start[i] - 1:
                p += 1
            q = p
            while q < first[r] and start[q] <= end[i] + 1:
                if white[q] == white[i]:
                    if white[i] or (start[q] <= end[i] and end[q] >= start[i]):
                        _union(parent, i, q)
                q += 1
    for i in range(n):
        border[i] = False
    for i in range(n):
        if not white[i] and (row[i] == 0 or row[i] == h - 1 or start[i] == 0 or end[i] == w - 1):
            border[_find(parent, i)] = True
    if fill:
        for i in range(n):
            if not white[i] and not border[_find(parent, i)]:
                _union(parent, i - 1, i + 1)
    return n


@nb.njit(**_JIT)
def _run_owner(i, fill, white, parent, border):
    """The root of the filled component that run ``i`` belongs to, or -1 (background)."""
    if white[i]:
        return _find(parent, i)
    if fill and not border[_find(parent, i)]:
        return _find(parent, i - 1)
    return -1


@nb.njit(**_JIT)
def _runs_buffers(h, w):
    cap = h * (w + 1)
    return (np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap, np.bool_),
            np.empty(cap, np.int64), np.empty(h + 1, np.int64), np.empty(cap, np.bool_))


@nb.njit(**_JIT)
def _component_stats(n, fill, start, end, row, white, parent, border, row0, col0, tip_col, tip_row,
                     size, gap2, cmax, rmin, rmax):
    """Pixels, smallest squared gap to the tip, max col, min and max row of every filled component (at its root)."""
    for i in range(n):
        size[i] = 0
        gap2[i] = np.inf
        cmax[i] = -1
        rmin[i] = 1 << 62
        rmax[i] = -1
    for i in range(n):
        root = _run_owner(i, fill, white, parent, border)
        if root < 0:
            continue
        size[root] += end[i] - start[i] + 1
        g = _run_gap2(row[i], start[i], end[i], row0, col0, tip_col, tip_row)
        if g < gap2[root]:
            gap2[root] = g
        cmax[root] = max(cmax[root], end[i])
        rmin[root] = min(rmin[root], row[i])
        rmax[root] = max(rmax[root], row[i])


@nb.njit(**_JIT)
def _counted(i, size, gap2, cmax, col0, tip_col, seed_radius, seed2, mouth):
    """`measure.pick_void`'s rule for the component at root ``i``: (counted, seeded)."""
    seeded = gap2[i] <= seed2
    counted = seeded
    if not counted and mouth and float(cmax[i] + col0) > tip_col:
        counted = math.sqrt(gap2[i]) <= seed_radius + math.sqrt(size[i] / math.pi)
    return counted, seeded


@nb.njit(**_JIT)
def pick_runs(mask, fill, tip_col, tip_row, seed_radius, seed2, mouth, want_largest, region, largest, info):
    """`measure.fill_holes` (with ``fill``) and `measure.pick_void` of a mask, on its row runs.

    Writes ``region`` (the counted components) and, with ``want_largest``,
    ``largest`` (the first, in label order, of the components of largest
    equivalent radius that reach right of the tip column, the free board
    left out: a component that meets the top and both sides), both (h, w)
    bool, and ``info`` (float64, 8): the counted components' smallest
    squared gap (inf if none), whether one is seeded, whether one is counted
    by the lift allowance alone, whether there is a largest component, its
    squared gap, its pixels, and whether it is counted.
    """
    h, w = mask.shape
    start, end, row, white, parent, first, border = _runs_buffers(h, w)
    n = _label_runs(mask, fill, start, end, row, white, parent, first, border)
    cap = start.shape[0]
    size = np.empty(cap, np.int64)
    gap2 = np.empty(cap, np.float64)
    cmax = np.empty(cap, np.int64)
    rmin = np.empty(cap, np.int64)
    rmax = np.empty(cap, np.int64)
    origin = np.int64(0)  # (not the literal 0: the inner helpers then compile once for both callers)
    _component_stats(n, fill, start, end, row, white, parent, border, origin, origin, tip_col, tip_row,
                     size, gap2, cmax, rmin, rmax)
    cmin = np.full(cap, w, np.int64)
    if want_largest:
        for i in range(n):
            root = _run_owner(i, fill, white, parent, border)
            if root >= 0 and start[i] < cmin[root]:
                cmin[root] = start[i]
    keep = np.zeros(n, np.bool_)
    best = -1
    best_r = -1.0
    gap_min = np.inf
    any_seeded = False
    any_lifted = False
    for i in range(n):
        if not white[i] or parent[i] != i:
            continue
        counted, seeded = _counted(i, size, gap2, cmax, origin, tip_col, seed_radius, seed2, mouth)
        keep[i] = counted
        if counted:
            gap_min = min(gap_min, gap2[i])
            any_seeded = any_seeded or seeded
            any_lifted = any_lifted or not seeded
        free_board = rmin[i] == 0 and cmin[i] == 0 and cmax[i] == w - 1
        if want_largest and float(cmax[i]) > tip_col and not free_board:
            rad = math.sqrt(size[i] / math.pi)
            if rad > best_r:
                best_r = rad
                best = i
    region[:] = False
    if want_largest:
        largest[:] = False
    for i in range(n):
        root = _run_owner(i, fill, white, parent, border)
        if root < 0:
            continue
        if keep[root]:
            region[row[i], start[i]:end[i] + 1] = True
        if want_largest and root == best:
            largest[row[i], start[i]:end[i] + 1] = True
    info[0] = gap_min
    info[1] = 1.0 if any_seeded else 0.0
    info[2] = 1.0 if any_lifted else 0.0
    info[3] = 1.0 if best >= 0 else 0.0
    info[4] = gap2[best] if best >= 0 else np.nan
    info[5] = size[best] if best >= 0 else 0.0
    info[6] = 1.0 if best >= 0 and keep[best] else 0.0


@nb.njit(**_JIT)
def level_void_sizes(opened, thresholds, row0, col0, tip_col, tip_row, seed_radius, seed2, mouth, out):
    """Size of the void of ``opened >= k`` for every k of ``thresholds``, by `measure.pick_void`'s rules.

    ``opened`` (h, w) is a grey-opened count map of the crop whose top-left
    pixel is (``row0``, ``col0``) of the image. Per threshold the mask's holes
    (black components off the crop's edge) are filled and its components
    found on row runs (`_label_runs`); a component counts when its nearest
    pixel centre (holes included) is within ``seed_radius`` of the tip
    (``gap**2 <= seed2``), or, with ``mouth``, when it also reaches right of
    the tip column and ``gap <= seed_radius + sqrt(pixels / pi)``. Writes
    ``out[j]`` = (pixels, max col, min row, max row) of the counted pixels,
    image coordinates; pixels 0 when none counts.
    """
    h, w = opened.shape
    start, end, row, white, parent, first, border = _runs_buffers(h, w)
    cap = start.shape[0]
    size = np.empty(cap, np.int64)
    gap2 = np.empty(cap, np.float64)
    cmax = np.empty(cap, np.int64)
    rmin = np.empty(cap, np.int64)
    rmax = np.empty(cap, np.int64)
    mask = np.empty((h, w), np.bool_)
    fill = np.bool_(True)  # a bool, not the literal True: the helpers compile once for this and `pick_runs`
    for j in range(thresholds.shape[0]):
        k = thresholds[j]
        for r in range(h):
            for c in range(w):
                mask[r, c] = opened[r, c] >= k
        n = _label_runs(mask, fill, start, end, row, white, parent, first, border)
        _component_stats(n, fill, start, end, row, white, parent, border, row0, col0, tip_col, tip_row,
                         size, gap2, cmax, rmin, rmax)
        pixels = 0
        max_col = -1
        min_row = h + row0
        max_row = -1
        for i in range(n):
            if not white[i] or parent[i] != i:
                continue
            counted, _ = _counted(i, size, gap2, cmax, col0, tip_col, seed_radius, seed2, mouth)
            if counted:
                pixels += size[i]
                max_col = max(max_col, cmax[i] + col0)
                min_row = min(min_row, rmin[i] + row0)
                max_row = max(max_row, rmax[i] + row0)
        out[j, 0] = pixels
        out[j, 1] = max_col
        out[j, 2] = min_row
        out[j, 3] = max_row


@nb.njit(**_JIT)
def bootstrap_void_sizes(white, weights, thresholds, half_widths, open_px, row0, col0, tip_col, tip_row,
                         seed_radius, seed2, mouth, out):
    """`level_void_sizes` of the weighted count map of every replicate.

    ``white`` (N, h, w) uint8 holds the frames' white masks in the crop,
    ``weights`` (B, N) how often each frame is drawn in each replicate;
    replicate ``b``'s counts are ``sum_t weights[b, t] * white[t]`` (int16:
    N below 32768), opened by the disc (``open_px`` False: a radius below
    1 px, no opening). Writes ``out[b]`` (L, 4).
    """
    nf, h, w = white.shape
    counts = np.empty((h, w), dtype=np.int16)
    opened = np.empty((h, w), dtype=np.int16)
    for b in range(weights.shape[0]):
        counts[:] = 0
        for t in range(nf):
            wt = np.int16(weights[b, t])
            if wt == 0:
                continue
            for r in range(h):
                src = white[t, r]
                dst = counts[r]
                for c in range(w):
                    dst[c] += wt * src[c]
        if open_px:
            grey_open_disc(counts, half_widths, opened)
        else:
            opened[:] = counts
        level_void_sizes(opened, thresholds, row0, col0, tip_col, tip_row, seed_radius, seed2, mouth, out[b])


@nb.njit(**_JIT)
def overlaps(masks, mask, out):
    """``out[t]`` = pixels white in both ``masks[t]`` (N, h, w) and ``mask`` (h, w)."""
    nf, h, w = masks.shape
    for t in range(nf):
        total = 0
        for r in range(h):
            a = masks[t, r]
            b = mask[r]
            row = np.uint32(0)
            for c in range(w):
                row += a[c] & b[c]
            total += row
        out[t] = total


@nb.njit(**_JIT)
def region_moments(mask, out):
    """Pixels, min row, max row, min col, max col, sum of rows, sum of cols of ``mask`` (int64, 7)."""
    h, w = mask.shape
    n = 0
    r0, r1, c0, c1 = h, -1, w, -1
    sr = 0
    sc = 0
    for r in range(h):
        line = mask[r]
        for c in range(w):
            if line[c]:
                n += 1
                sr += r
                sc += c
                c0 = min(c0, c)
                c1 = max(c1, c)
                if r < r0:
                    r0 = r
                r1 = r
    out[0] = n
    out[1] = r0
    out[2] = r1
    out[3] = c0
    out[4] = c1
    out[5] = sr
    out[6] = sc
