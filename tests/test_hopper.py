"""The hopper check's bin (validation/hopper), small and fast: a column of LIGGGHTS's settled beads in a
bin of the same STL generator, its weight on the mesh walls, then the discharge through the orifice."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "validation" / "hopper"))
import tuyere_hopper as hop

W, H, RATIO = 0.045, 0.06, 5  # a bin of 15 d, 3 D wide; D = 5 d


@pytest.fixture(scope="module")
def column(tmp_path_factory):
    """The beads of bed.dump.gz within the small bin's inscribed circle (less a radius and 0.1 mm) and
    below 18 mm: ~1100 beads, a bed 1.2 D deep, resting on bin + plug for 50 ms."""
    bin_, plug = hop.meshes(RATIO * hop.run.d, tmp_path_factory.mktemp("hopper"), W, H)
    closed = hop.system((bin_, plug))
    s = hop.bed(closed)
    axis = s.position[:, [0, 2]] - hop.SHIFT[[0, 2]]
    apothem = 0.5 * W * math.cos(math.pi / hop.run.N_SEG)
    keep = (np.hypot(*axis.T) < apothem - s.radius - 1e-4) & (s.position[:, 1] < hop.FLOOR + 0.018)
    s = closed.new_state(s.position[keep], s.radius[keep], hop.run.MAT["rho"])
    closed.step(s, 1000)
    return closed, bin_, s


def test_the_mesh_walls_carry_the_bed(column):
    """Closed, the bin and the plug carry the bed's weight: their vertical loads, averaged over ten
    snapshots 5 ms apart, within 2 % of m g (one snapshot of a settled bed scatters by ~1 % with the
    residual motion, docs/dem.md, Wall loads), and nothing leaves the bin sideways."""
    closed, _, s = column
    s = s.copy()
    load = []
    for _ in range(10):
        closed.step(s, 100)
        f = closed.wall_forces(s)
        load.append(-(f["bin"][1] + f["plug"][1]))
    assert s.count > 800
    assert np.mean(load) == pytest.approx(s.mass.sum() * hop.run.g, rel=0.02)


def test_the_bed_drains_through_the_orifice_at_beverloos_rate(column):
    """Opened (the plug dropped), beads leave only through the hole: every centre less than a diameter
    below the floor lies within D/2 of the axis. The rate, fitted over 0.1-0.2 s (~100 beads) (after the opening
    transient, ~4 sqrt(D/g)), lies within 0.7-1.5 of Beverloo's C rho_b sqrt(g) (D - k d)^2.5
    (C 0.58, k 1.5, rho_b 1622 kg/m^3 of the LIGGGHTS bed's core; 0.98 of it when written): LIGGGHTS's own rate at D = 5 d in the
    full bin is 1.15 of it, and this bed is shallow (1.2 D, Beverloo's law asks for a few D) and narrow
    (W = 3 D, the wall's annulus a larger share of its packing), so a broad band: a rate tens of per cent
    off it would be a discharge gone wrong."""
    _, bin_, s = column
    s = s.copy()
    opened = hop.system((bin_,))
    s.mesh_contacts, s.list_built = None, False
    d, D = hop.run.d, RATIO * hop.run.d
    t, inside, mass = [], [], s.mass[0]
    for _ in range(40):
        opened.step(s, 100)
        y = s.position[:, 1]
        through = (y < hop.FLOOR) & (y > hop.FLOOR - d)
        r = np.hypot(*(s.position[through][:, [0, 2]] - hop.SHIFT[[0, 2]]).T)
        assert np.all(r < D / 2)
        t.append(s.time)
        inside.append(np.count_nonzero(y > hop.FLOOR))
        out = y < hop.DROP
        if out.any():
            s = s.changed(~out, opened.new_state(np.zeros((0, 3)), d / 2, hop.run.MAT["rho"],
                                                 chunks=s.chunk.shape[0] - 1))
    t = np.array(t) - t[0] + 0.005
    fit = t >= 0.1
    rate = -np.polyfit(t[fit], np.array(inside)[fit] * mass, 1)[0]
    beverloo = 0.58 * 1622 * math.sqrt(hop.run.g) * (D - 1.5 * d) ** 2.5
    assert 0.7 < rate / beverloo < 1.5, rate / beverloo
