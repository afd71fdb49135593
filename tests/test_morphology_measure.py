"""Opening, connectivity to the tip, sizes, IoU and boundary reach, by hand."""

import numpy as np
import pytest
from scipy import ndimage as ndi

from tuyere.morphology.measure import (
    boundary_reach,
    disc_footprint,
    estimate_pore_radius,
    fill_holes,
    iou,
    measure_region,
    open_counts,
    open_disc,
    pick_void,
    region_map,
    void_region,
)
from tuyere.morphology.synthetic import _paint_discs, triangular_bed


def _scipy_opening(mask, radius):
    """Reference: scipy with the same disc, the image padded so that the
    outside counts as white for the erosion and black for the dilation."""
    fp = disc_footprint(radius)
    r = fp.shape[0] // 2
    padded = np.pad(mask, r, constant_values=True)
    er = ndi.binary_erosion(padded, structure=fp)[r:-r, r:-r]
    return ndi.binary_dilation(er, structure=fp)


@pytest.mark.parametrize("radius", [1, 2.5, 4, 7])
def test_open_disc_equals_scipy_on_random_masks(radius):
    rng = np.random.default_rng(int(radius * 10))
    mask = ndi.binary_dilation(rng.random((70, 90)) < 0.03, iterations=3)
    assert (open_disc(mask, radius) == _scipy_opening(mask, radius)).all()


def test_disc_footprint_counts():
    # lattice points with x^2 + y^2 <= r^2 (Gauss circle problem): 5, 13, 29
    assert [disc_footprint(r).sum() for r in (1, 2, 3)] == [5, 13, 29]


def test_opening_drops_pores_of_a_packing_and_keeps_a_cavity():
    rng = np.random.default_rng(0)
    img = np.full((200, 200, 3), 255, np.uint8)
    centres = triangular_bed(200, 200, 8.0, gap=1.0, jitter=0.3, rng=rng)
    _paint_discs(img, centres, 8.0, (0, 0, 0))
    white = img[..., 0] > 128
    yy, xx = np.mgrid[:200, :200]
    cavity = (xx - 100) ** 2 + (yy - 100) ** 2 <= 40 ** 2
    white |= cavity
    assert (white & ~cavity).sum() > 1000      # there are pores ...
    opened = open_disc(white, 8)
    # ... the opening removes every one of them (inscribed radius ~ 17/sqrt(3) - 8 = 1.8 px)
    # except where they touch the cavity; the cavity (a disc of 40 px) is kept whole
    assert opened[cavity].all()
    assert not opened[(xx - 100) ** 2 + (yy - 100) ** 2 > 50 ** 2].any()


def test_fill_holes_equals_scipy():
    rng = np.random.default_rng(7)
    for _ in range(3):
        mask = ndi.binary_dilation(rng.random((60, 80)) < 0.05, iterations=2)
        assert (fill_holes(mask) == ndi.binary_fill_holes(mask)).all()
    ring = np.zeros((9, 9), bool)
    ring[2:7, 2:7] = True
    ring[4, 4] = False
    assert fill_holes(ring)[4, 4] and fill_holes(ring).sum() == 25


def _tip_rule(mask, tip, seed_radius):
    return pick_void(mask, tip, seed_radius=seed_radius, rule="tip").region


def test_tip_rule_keeps_only_the_component_at_the_tip():
    m = np.zeros((20, 30), bool)
    m[5:10, 5:12] = True     # touches the tip
    m[5:10, 20:25] = True    # apart
    r = _tip_rule(m, (4.0, 7.0), 1.5)
    assert r.sum() == 35 and not r[:, 20:].any()
    assert not _tip_rule(m, (15.0, 15.0), 1.5).any()


def test_run_seed_reaches_past_the_rim_beside_a_narrow_tuyere():
    from tuyere.case import load_case
    from tuyere.runner import run_seed_radius

    tiny, slot = load_case("tiny"), load_case("paper-slot")
    assert run_seed_radius(tiny) == pytest.approx(tiny.tuyere.side / 2)  # the tuyere spans the thickness
    assert run_seed_radius(slot) == pytest.approx(0.0886 / 2 + 0.04)     # half side + one sphere
    # a void whose edge is 80 mm from the tip (a 0.9 d rim beyond the mouth's half side), at 2 mm/px
    mm = 2.0
    yy, xx = np.mgrid[0:200, 0:300]
    tip = (50.0, 100.0)
    void = (xx - (tip[0] + 80 / mm + 30)) ** 2 + (yy - tip[1]) ** 2 <= 30**2
    assert not _tip_rule(void, tip, 1000 * 0.0886 / 2 / mm).any()
    assert _tip_rule(void, tip, 1000 * run_seed_radius(slot) / mm).sum() == void.sum()


def test_void_region_excludes_a_pore_channel():
    # a 30x30 void at the tip with a 2-px-wide channel leading to a far pore
    m = np.zeros((60, 100), bool)
    m[15:45, 1:31] = True
    m[29:31, 31:80] = True   # the thin channel
    m[25:35, 80:90] = True   # a 10x10 pore-sized room at its end
    v = void_region(m, (0.0, 30.0), pore_radius=4)
    # the opening rounds the square's corners (it can lose at most the 4 x 4
    # box of each corner) but keeps its inside, takes the channel's mouth
    # (col 31, covered by discs inside the square) and drops the channel
    # and the room beyond it
    assert v[19:41, 1:31].all() and v[15:45, 5:27].all()
    assert not v[:, 32:].any() and v.sum() >= 900 - 4 * 16


def test_measure_region_hand_values():
    m = np.zeros((10, 10), bool)
    m[4:7, 3:7] = True
    s = measure_region(m, tip=(2.0, 5.0), mm_per_px=2.0)
    # cols 3..6 reach 6.5 - 2 = 4.5 px; rows 4..6 span 3 px; 12 px of 4 mm2
    assert (s.depth_mm, s.height_mm, s.area_mm2, s.pixels) == (9.0, 6.0, 48.0, 12)
    assert s.aspect == pytest.approx(6.0 / 9.0)
    assert s.centroid_mm == (5.0, 0.0)
    empty = measure_region(np.zeros((4, 4), bool), tip=(0, 0), mm_per_px=1.0)
    assert (empty.depth_mm, empty.height_mm, empty.area_mm2, empty.aspect, empty.centroid_mm) == (0, 0, 0, None, None)


def test_iou_hand_values():
    a = np.zeros((4, 4), bool)
    b = np.zeros((4, 4), bool)
    a[:2] = True      # 8 px
    b[1:3] = True     # 8 px, 4 shared
    assert iou(a, b) == pytest.approx(4 / 12)
    assert iou(a, a) == 1.0
    assert np.isnan(iou(np.zeros((2, 2), bool), np.zeros((2, 2), bool)))


def test_region_map():
    lo = np.array([[1, 1, 1, 0]], bool)
    hi = np.array([[0, 1, 0, 0]], bool)
    assert region_map(lo, hi).tolist() == [[1, 2, 1, 0]]


def test_boundary_reach_of_a_disc_with_a_hole():
    yy, xx = np.mgrid[:101, :101]
    disc = (xx - 50) ** 2 + (yy - 50) ** 2 <= 30 ** 2
    disc[(xx - 60) ** 2 + (yy - 50) ** 2 <= 4 ** 2] = False    # a particle inside the void
    reach = boundary_reach(disc, (50.0, 50.0), angles_deg=[0, 45, 90, 180, 270], step=0.25)
    # the farthest sample inside: 30 px, within half a pixel of rounding
    assert np.allclose(reach, 30.0, atol=0.75)
    assert np.isnan(boundary_reach(np.zeros((10, 10), bool), (5, 5), angles_deg=[0])[0])
    # a void ahead of a tip on a wall: a ray back into the wall meets only the tip pixel
    ahead = np.zeros((20, 20), bool)
    ahead[5:15, 10:18] = True
    r = boundary_reach(ahead, (9.6, 10.0), angles_deg=[0, 180])
    assert r[0] == pytest.approx(17 - 9.6, abs=0.5) and np.isnan(r[1])


def test_estimate_pore_radius_lies_between_pore_and_particle():
    rng = np.random.default_rng(2)
    img = np.full((240, 240), 255, np.uint8)
    img3 = np.stack([img] * 3, -1)
    _paint_discs(img3, triangular_bed(240, 240, 8.0, gap=1.0, jitter=0.3, rng=rng), 8.0, (0, 0, 0))
    white = img3[..., 0] > 128
    r = estimate_pore_radius(white)
    # pores of a triangular packing of pitch 17 have an inscribed radius of
    # about 17/sqrt(3) - 8 = 1.8 px (the jitter of 0.3 px widens some)
    assert 1.8 < r < 8
    # no pore survives the opening away from the image edge (where the
    # outside counts as white, so cut pores open onto it)
    assert not open_disc(white, r)[8:-8, 8:-8].any()
    # a projection with no pores gives the minimal opening
    assert estimate_pore_radius(np.zeros((50, 50), bool)) == 1.0


def _disc(shape, centre, radius):
    yy, xx = np.mgrid[:shape[0], :shape[1]]
    return (xx - centre[0]) ** 2 + (yy - centre[1]) ** 2 <= radius ** 2


def test_mouth_rule_counts_a_region_nearer_than_its_own_size():
    # a tip at (20, 100) with a seed of 3 px; discs straight above it, their
    # nearest pixel centre 15 px from the tip (centre 15 + R px away)
    tip, shape = (20.0, 100.0), (200, 200)
    big = _disc(shape, (20, 100 - 15 - 20), 20)        # equivalent radius ~20 px >= 15 - 3
    small = _disc(shape, (20, 100 - 15 - 5), 5)        # ~5 px < 15 - 3: a bubble farther off than its size
    for mask, counted in ((big, True), (small, False)):
        pick = pick_void(mask, tip, seed_radius=3.0, largest=True)
        assert pick.region.any() == counted and pick.kind == ("lifted" if counted else "none")
        assert pick.largest_gap_px == 15.0 and pick.largest_radius_px == pytest.approx(np.sqrt(mask.sum() / np.pi))
        assert (pick.largest == mask).all()
        assert not pick_void(mask, tip, seed_radius=3.0, rule="tip").region.any()
    # with the seed reaching it, the small one is the tip's under either rule
    assert pick_void(small, tip, seed_radius=15.0).region.sum() == small.sum()
    assert pick_void(small, tip, seed_radius=15.0).kind == "tip"
    # a region wholly behind the tip (above the tuyere) is not in front of it
    behind = _disc(shape, (20 - 25, 100 - 15 - 20), 20) & (np.mgrid[:200, :200][1] < 20)
    pick = pick_void(behind, tip, seed_radius=3.0, largest=True)
    assert not pick.region.any() and pick.largest is None


def test_mouth_rule_keeps_the_tip_component_and_adds_the_lifted_one():
    tip, shape = (20.0, 100.0), (200, 200)
    at_tip = _disc(shape, (24, 100), 4)
    lifted = _disc(shape, (50, 45), 30)           # its nearest pixel ~32.6 px off, within 5 + ~30
    far = _disc(shape, (170, 170), 10)
    pick = pick_void(at_tip | lifted | far, tip, seed_radius=5.0, largest=True)
    assert (pick.region == (at_tip | lifted)).all()
    assert pick.gap_px == 0.0 and pick.kind == "tip+lifted"
    assert (pick.largest == lifted).all()
    assert (pick_void(at_tip | lifted | far, tip, seed_radius=5.0, rule="tip").region == at_tip).all()


def test_the_free_board_is_never_the_largest_region_in_front_of_the_tip():
    # the white band above a bed surface at row 40 across the whole view, and a void 50 px off a tip
    # at (20, 150) with a seed of 3 px: neither counted (the band's allowance ~50 px against its gap of 111 px)
    tip, shape = (20.0, 150.0), (200, 200)
    board = np.zeros(shape, bool)
    board[:40] = True
    cavity = _disc(shape, (60, 100), 12)
    pick = pick_void(board | cavity, tip, seed_radius=3.0, largest=True)
    assert not pick.region.any()
    assert (pick.largest == cavity).all() and pick.largest_radius_px == pytest.approx(np.sqrt(cavity.sum() / np.pi))
    # a band that stops short of one side (a bed heaped against the right wall) is a region like any other
    heap = board.copy()
    heap[:, 190:] = False
    assert (pick_void(heap | cavity, tip, seed_radius=3.0, largest=True).largest == heap).all()
    # seeded, the band is counted: a void open to the surface (and still not the largest uncounted region)
    chimney = board.copy()
    chimney[40:151, 15:26] = True
    pick = pick_void(chimney | cavity, tip, seed_radius=3.0, largest=True)
    assert (pick.region == chimney).all() and pick.kind == "tip"
    assert (pick.largest == cavity).all()


def _pick_by_scipy(opened, tip, seed_radius, rule):
    """Reference for `pick_void`: scipy's labels and a pixel-by-pixel gap (the implementation before 2026-12-18)."""
    labels, n = ndi.label(opened, structure=np.ones((3, 3), bool))
    if n == 0:
        return np.zeros(opened.shape, bool), None, "none", None
    col, row = tip
    boxes = ndi.find_objects(labels)
    gap2 = np.empty(n)
    for i, (rs, cs) in enumerate(boxes):
        yy, xx = np.ogrid[rs, cs]
        gap2[i] = ((xx - col) ** 2 + (yy - row) ** 2)[labels[rs, cs] == i + 1].min()
    gap = np.sqrt(gap2)
    ahead = np.array([cs.stop - 1 > col for _, cs in boxes])
    radius = np.sqrt(np.bincount(labels.ravel(), minlength=n + 1)[1:] / np.pi)
    seeded = gap2 <= seed_radius ** 2
    counted = seeded | (ahead & (gap <= seed_radius + radius)) if rule == "mouth" else seeded
    kind = "+".join(k for k, f in (("tip", seeded.any()), ("lifted", (counted & ~seeded).any())) if f) or "none"
    h, w = opened.shape
    board = np.array([rs.start == 0 and cs.start == 0 and cs.stop == w for rs, cs in boxes])  # the free board
    candidate = ahead & ~board
    big = labels == int(np.argmax(np.where(candidate, radius, -1.0))) + 1 if candidate.any() else None
    return (np.concatenate([[False], counted])[labels], float(gap[counted].min()) if counted.any() else None,
            kind, big)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("rule", ["mouth", "tip"])
def test_pick_void_on_row_runs_equals_scipy_labels(seed, rule):
    """Blobs, rings with islands in their holes, components touching the edge: the same void, bit for bit."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:80, :110]
    mask = ndi.binary_dilation(rng.random((80, 110)) < 0.004, iterations=int(rng.integers(1, 5)))
    for _ in range(3):
        cx, cy, r = rng.uniform(10, 100), rng.uniform(10, 70), rng.uniform(6, 20)
        mask |= np.abs(np.hypot(xx - cx, yy - cy) - r) < 2          # a ring ...
        mask |= np.hypot(xx - cx, yy - cy) < r / 3                  # ... with an island in its hole
    tip = (rng.uniform(0, 40), rng.uniform(20, 60))
    for fill in (False, True):
        m = fill_holes(mask) if fill else mask
        want = _pick_by_scipy(m, tip, 6.5, rule)
        got = pick_void(m, tip, seed_radius=6.5, rule=rule, largest=True)
        assert (got.region == want[0]).all() and got.gap_px == want[1] and got.kind == want[2]
        assert (got.largest is None) == (want[3] is None)
        if want[3] is not None:
            assert (got.largest == want[3]).all()
    # filling and picking in one pass (void_region) equals filling, then picking
    assert (void_region(mask, tip, pore_radius=2.0, seed_radius=6.5, rule=rule)
            == _pick_by_scipy(ndi.binary_fill_holes(open_disc(mask, 2.0)), tip, 6.5, rule)[0]).all()


@pytest.mark.parametrize("radius", [0.5, 1, 2.5, 4, 7])
def test_open_counts_is_open_disc_at_every_threshold(radius):
    rng = np.random.default_rng(int(radius * 10))
    counts = sum(ndi.binary_dilation(rng.random((60, 75)) < 0.01, iterations=4).astype(np.int32) for _ in range(9))
    opened = open_counts(counts, radius)
    for k in range(1, 10):
        assert ((opened >= k) == open_disc(counts >= k, radius)).all(), k


def test_open_disc_kernels_agree_with_int32_runs():
    """Discs of 254 px and more use int32 row runs instead of uint8: the same erosion and dilation."""
    from tuyere.morphology import _kernels
    from tuyere.morphology.measure import disc_half_widths

    rng = np.random.default_rng(3)
    mask = ndi.binary_dilation(rng.random((70, 90)) < 0.03, iterations=3)
    hw = disc_half_widths(6.5)
    for kernel in (_kernels.erode_disc, _kernels.dilate_disc):
        a, b = np.empty_like(mask), np.empty_like(mask)
        kernel(mask, hw, np.empty(mask.shape, np.uint8), 255, a)
        kernel(mask, hw, np.empty(mask.shape, np.int32), 1 << 30, b)
        assert (a == b).all()
