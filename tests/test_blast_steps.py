"""The gas steps between two frames: equal to within one DEM step, none a sliver."""

import math

import pytest

from tuyere.blast import frame_step


@pytest.mark.parametrize("n_max", [1, 2, 7, 34, 400])
def test_steps_to_a_frame_are_equal_and_land_on_it(n_max):
    for n_left in range(1, 801):
        steps, left = [], n_left
        while left > 0:
            steps.append(frame_step(n_max, left))
            left -= steps[-1]
        assert sum(steps) == n_left and max(steps) <= n_max
        assert len(steps) == math.ceil(n_left / n_max)  # no more gas steps than the stable step needs
        assert max(steps) - min(steps) <= 1  # cutting only the last (34, ..., 34, 2) once made p swing


def test_a_frame_already_reached_takes_one_step():
    assert frame_step(34, 0) == 1 and frame_step(0, 5) == 1
