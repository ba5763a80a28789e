"""The grid's frame conversions are the numpy formulas they replaced, bit for bit, at any origin."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lad.core.types import Pose2D
from lad.world.grid import OccupancyGrid


@np.errstate(all="ignore")  # inf and nan points: numpy warns, the kernels do not
def _reference(grid, points):
    p = np.atleast_2d(np.asarray(points, dtype=np.float64)) - [grid.origin.x, grid.origin.y]
    c, s = np.cos(grid.origin.yaw), np.sin(grid.origin.yaw)
    g = np.stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]], axis=1) / grid.resolution
    local = g * grid.resolution
    back = np.stack([c * local[:, 0] - s * local[:, 1] + grid.origin.x,
                     s * local[:, 0] + c * local[:, 1] + grid.origin.y], axis=1)
    cells = np.floor(g).astype(np.int64)
    h, w = grid.shape
    inside = (cells[:, 0] >= 0) & (cells[:, 0] < w) & (cells[:, 1] >= 0) & (cells[:, 1] < h)
    return g, back, (np.clip(cells[:, 1], 0, h - 1), np.clip(cells[:, 0], 0, w - 1), inside)


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 30), yaw=st.sampled_from([0.0, 0.3, -2.0, np.pi / 2]))
def test_frame_conversions_equal_the_numpy_formulas(seed, n, yaw):
    rng = np.random.default_rng(seed)
    grid = OccupancyGrid(np.zeros((40, 60), np.int8), 0.05, Pose2D(-1.3, 0.7, yaw))
    points = rng.uniform(-4.0, 6.0, (n, 2))
    points[rng.random(n) < 0.1] = np.round(points[0] / 0.05) * 0.05  # on cell boundaries
    g, back, cells = _reference(grid, points)
    np.testing.assert_array_equal(grid.map_to_grid(points), g)
    np.testing.assert_array_equal(grid.grid_to_map(g), back)
    for got, expected in zip(grid.cell_of(points), cells, strict=True):
        np.testing.assert_array_equal(got, expected)
    assert grid.map_to_grid(points[0]).shape == (1, 2)  # one point is a batch of one


def test_cell_of_off_grid_and_non_finite_points_is_outside():
    grid = OccupancyGrid(np.zeros((10, 10), np.int8), 0.1)
    points = np.array([[np.nan, 0.5], [np.inf, 0.5], [0.5, -np.inf], [1e300, 0.5], [-0.01, 0.5], [0.55, 0.55]])
    _, _, expected = _reference(grid, points)
    for got, want in zip(grid.cell_of(points), expected, strict=True):
        np.testing.assert_array_equal(got, want)
