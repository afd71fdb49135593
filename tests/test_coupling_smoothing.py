"""Diffusion smoothing of the solid fraction: conservation, the smoothing length, and the
jump of the centre mapping it damps."""

import numpy as np
import pytest

from tuyere.case import load_case
from tuyere.coupling.smoothing import SolidSmoothing
from tuyere.coupling.void_fraction import CellGeometry, map_particles, void_fraction
from tuyere.gas import GasGrid


def test_solid_volume_is_kept_with_walls_outlet_and_tuyere():
    grid = GasGrid.from_case(load_case("tiny"))
    assert grid.blocked.any()
    rng = np.random.default_rng(3)
    solid = np.where(grid.blocked, 0.0, rng.uniform(0, 0.7, grid.shape))
    smoothed = SolidSmoothing.of_grid(grid, 0.03)(solid)
    assert smoothed.sum() == pytest.approx(solid.sum(), rel=1e-12)
    assert np.all(smoothed[grid.blocked] == 0.0)  # nothing diffuses into the tuyere
    assert smoothed.std() < 0.5 * solid.std()


def test_uniform_field_is_unchanged():
    grid = GasGrid.box((1.0, 1.0, 0.2), (20, 20, 4))
    smoothed = SolidSmoothing.of_grid(grid, 0.1)(np.full(grid.shape, 0.6))
    assert np.abs(smoothed - 0.6).max() < 1e-12


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("length", [0.05, 0.12])
def test_point_spreads_with_variance_two_length_squared(length, axis):
    # (1 - L^2 lap_h) g = delta gives sum x^2 g = 2 L^2 exactly on the discrete grid
    # (sum g lap_h(x^2) = 2 sum g): the variance of the continuous kernel exp(-|x|/L) / 2L
    h, n = 0.02, 401  # the point 200 cells (33 L or more) from the periodic wrap
    shape = [1, 1, 1]
    shape[axis] = n
    grid = GasGrid.box([h * c for c in shape], shape, bc=("periodic", "periodic", "periodic"))
    point = np.zeros(n)
    point[n // 2] = 1.0
    g = SolidSmoothing.of_grid(grid, length)(point.reshape(shape)).ravel()
    x = (np.arange(n) - n // 2) * h
    assert g.sum() == pytest.approx(1.0, rel=1e-12)
    assert np.sum(g * x**2) == pytest.approx(2 * length**2, rel=1e-9)
    assert np.sum(g * x) == pytest.approx(0.0, abs=1e-12)


def test_smoothing_damps_the_centre_mapping_jump():
    # a sphere's centre crossing a face of 44 mm cells moves 0.39 of a cell's eps at once
    geom = CellGeometry(np.zeros(3), np.full(3, 0.044), (10, 10, 4))
    grid = GasGrid.box((0.44, 0.44, 0.176), (10, 10, 4))
    smoothing = SolidSmoothing.of_grid(grid, 0.044)
    rad = np.array([0.02])
    vol = 4 / 3 * np.pi * rad**3
    jumps = {}
    for name, smooth in (("raw", None), ("smoothed", smoothing)):
        eps = [void_fraction(map_particles(np.array([[x, 0.22, 0.066]]), rad, geom, method="centre"), vol,
                             geom.cell_volume, smoothing=smooth) for x in (0.2195, 0.2205)]
        jumps[name] = np.abs(eps[1] - eps[0]).max()
    assert jumps["raw"] == pytest.approx(vol[0] / geom.cell_volume, rel=1e-12)
    assert jumps["smoothed"] < 0.25 * jumps["raw"]
