"""The raceway of a reduced-height paper-slot bed against blast velocity (slow: minutes).

Run with ``python -m pytest -m slow tests/test_raceway_slow.py``. The paper
(Section 3.4): no void when the blast cannot move the bed, a void of about
200 mm at the tuyere at 168 m/s, a larger one at 232 m/s.
"""

import json

import pytest

from tuyere import runner
from tuyere.case import load_case

REDUCED = ["domain.height=2.5", "particles.count=9000", "time.end=0.4", "morphology.window=[0.2, 0.4]",
           "gas.courant=20"]


@pytest.fixture(scope="module")
def voids(tmp_path_factory):
    root = tmp_path_factory.mktemp("raceway")
    out = {}
    for v in (40.0, 168.0, 232.0):
        case = load_case("paper-slot", REDUCED + [f"blast.velocity={v}"])
        run_dir = root / f"v{v:g}"
        runner.start_run(case, run_dir, mode="blast")
        out[v] = runner.blast_case(case, run_dir, quiet=True)
        (run_dir / "summary.json").write_text(json.dumps(out[v]))
    return out


@pytest.mark.slow
def test_no_void_when_the_blast_cannot_move_the_bed(voids):
    assert voids[40.0]["void_area_mm2"] < 0.25 * 3.1416 * 40.0**2  # less than one particle's disc


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "the preset's denser two-stage fill (solid fraction 0.60) leaves 2847 mm2 at 168 m/s on this reduced bed, "
    "less than a 40 mm disc; the one-stage loose fill (0.54) gave 230 x 146 mm; the paper reports ~200 mm "
    "(docs/validation.md section 2)"))
def test_a_void_at_168_and_a_larger_one_at_232(voids):
    a168, a232 = voids[168.0]["void_area_mm2"], voids[232.0]["void_area_mm2"]
    assert a168 > 3.1416 * 40.0**2  # more than a few particles' worth at the tuyere
    assert a232 > a168
    assert voids[232.0]["void_depth_mm"] >= voids[168.0]["void_depth_mm"]
