"""Rendering of a known particle set, worked out by hand."""

from types import SimpleNamespace

import numpy as np

import pytest

from tuyere.errors import CaseError
from tuyere.morphology.render import BACKGROUND, PARTICLE, WALL, View, camera_slab, render_frame, tuyere_tip_pixel

# 16 x 16 px over 2 x 2 m: 0.125 m a pixel (exact in binary)
VIEW = View(0.0, 2.0, 0.0, 2.0, 16, 16)
TUYERE = SimpleNamespace(outer=0.3, protrusion=0.3, axis_height=1.5)


def _count(img, colour):
    return int((img == np.asarray(colour, np.uint8)).all(axis=-1).sum())


def test_disc_area_and_position():
    # centre x = 1.0625 m -> col 1.0625/0.125 - 0.5 = 8; y = 0.6875 -> row (2 - 0.6875)/0.125 - 0.5 = 10
    img = render_frame([[1.0625, 0.6875, 0.05]], [0.25], view=VIEW)  # radius 2 px
    # lattice points within 2 px: 13
    assert _count(img, PARTICLE) == 13
    mask = (img == PARTICLE).all(-1)
    assert mask[10, 6] and mask[10, 10] and mask[8, 8] and mask[12, 8] and mask[9, 9]
    assert not mask[8, 7] and not mask[10, 11]
    assert _count(img, BACKGROUND) == 256 - 13


def test_tuyere_pixels_and_tip():
    img = render_frame(np.zeros((0, 3)), np.zeros(0), view=VIEW, tuyere=TUYERE)
    # cols with centre x <= 0.3: (c + 0.5) * 0.125 <= 0.3 -> c = 0, 1;
    # rows with centre y in [1.35, 1.65]: y = 2 - (r + 0.5) * 0.125 -> r = 3 (1.5625), 4 (1.4375)
    wall = (img == WALL).all(-1)
    assert wall.sum() == 4 and wall[3:5, 0:2].all()
    assert tuyere_tip_pixel(SimpleNamespace(tuyere=TUYERE), VIEW) == (1.9, 3.5)


def test_near_particles_are_drawn_over_far_ones_and_domain_outside_is_wall():
    far, near = (255, 0, 0), (0, 255, 0)
    pos = [[1.0625, 1.0625, 0.09], [1.0625, 1.0625, 0.01]]    # the first is nearer the viewer at +z
    img = render_frame(pos, [0.25, 0.5], view=VIEW, colors=np.array([near, far], np.uint8))
    assert _count(img, near) == 13 and _count(img, far) > 13
    # a domain 1.5 m long: cols with centre x > 1.5 (c >= 12) are wall
    img = render_frame(np.zeros((0, 3)), np.zeros(0), view=VIEW, domain=SimpleNamespace(length=1.5, height=2.0))
    assert (img[:, 12:] == WALL).all() and (img[:, :12] == BACKGROUND).all()


def test_view_from_case_scale():
    from tuyere.case import load_case

    v = View.from_case(load_case("paper-slot", force=True))
    assert (v.width, v.height) == (1280, 960)
    assert v.mm_per_px == 2600 / 1280


def test_front_camera_draws_only_the_slab_at_the_front_wall():
    near, deep = (255, 0, 0), (0, 255, 0)
    # the same spot: a small sphere 10 mm from the front wall (z = 0), a large one 90 mm from it
    pos = [[1.0625, 1.0625, 0.01], [1.0625, 1.0625, 0.09]]
    cols = np.array([near, deep], np.uint8)
    front = render_frame(pos, [0.25, 0.5], view=VIEW, colors=cols, slab=0.05)
    assert _count(front, near) == 13 and _count(front, deep) == 0 and _count(front, BACKGROUND) == 256 - 13
    # seen from the front wall the near sphere is on top of a deep one that lies in the slab too
    both = render_frame(pos, [0.25, 0.5], view=VIEW, colors=cols, slab=0.1)
    assert _count(both, near) == 13 and _count(both, deep) > 13
    # the projection, seen from +z, puts the sphere of larger z on top and hides the small one
    proj = render_frame(pos, [0.25, 0.5], view=VIEW, colors=cols)
    assert _count(proj, near) == 0 and _count(proj, deep) > 13


def test_camera_slab_defaults_and_checks():
    from tuyere.case import load_case

    cold = load_case("cold-model")
    assert camera_slab(cold) is None                                    # the preset's projection
    assert camera_slab(cold, "front") == pytest.approx(0.004)          # one largest diameter
    assert camera_slab(cold, "front", 0.002) == 0.002
    assert camera_slab(load_case("cold-model", ["morphology.camera=front", "morphology.slab=0.003"])) == 0.003
    with pytest.raises(CaseError, match="slab"):
        camera_slab(cold, "front", 0.02)                                # thicker than the 17.7 mm slot
    with pytest.raises(CaseError, match="camera 'side'"):
        camera_slab(cold, "side")
