"""Path geometry kernels against the plain-numpy formulas they replaced, bit for bit."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lad.control.path_geometry import (
    _closest_on_polyline,
    closest_point_on_path,
    cumulative_length,
    distance_to_path,
    point_to_path_distance,
    resample_path,
)


def _resample_reference(path, spacing):
    lengths = np.hypot(*np.diff(path, axis=0).T)
    pieces = np.maximum(1, np.ceil(lengths / spacing - 1e-9).astype(np.int64))
    parts = [path[i] + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (path[i + 1] - path[i])
             for i, n in enumerate(pieces)]
    return np.concatenate([*parts, path[-1:]], axis=0)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(2, 30), spacing=st.sampled_from([0.1, 0.05, 0.37, 2.0]))
def test_resample_path_equals_the_numpy_formula(seed, k, spacing):
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.normal(0.0, 0.4, (k, 2)), axis=0)
    path[rng.random(k) < 0.1] = path[0]  # repeated points: zero-length segments
    grid_like = np.round(path / 0.05) * 0.05  # planner output sits on cell centres and corners
    for p in (path, grid_like):
        np.testing.assert_array_equal(resample_path(p, spacing), _resample_reference(p, spacing))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), k=st.integers(1, 30), n=st.integers(1, 5))
def test_distance_to_path_agrees_with_closest_point(seed, k, n):
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.normal(0.0, 0.4, (k, 2)), axis=0)
    points = rng.normal(0.0, 2.0, (n, 2))
    distances = distance_to_path(points, path)
    for point, d in zip(points, distances, strict=True):
        _, closest, _ = closest_point_on_path(point, path)
        assert abs(d - np.hypot(*(point - closest))) <= 1e-12


def test_cumulative_length_is_numpys_running_sum_bit_for_bit():
    rng = np.random.default_rng(11)
    for _ in range(300):
        path = np.cumsum(rng.normal(0.0, float(rng.choice([1e-3, 0.1, 3.0])), (int(rng.integers(1, 300)), 2)), axis=0)
        expected = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
        assert np.array_equal(cumulative_length(path), expected)
    assert cumulative_length([[1.0, 2.0]]).tolist() == [0.0]


def _closest_reference(px, py, path):
    """The closest point's search as it was: ``hypot`` of every segment, the earliest least one kept."""
    best, best_i, best_t = np.hypot(px - path[0, 0], py - path[0, 1]), 0, 0.0
    for i in range(len(path) - 1):
        ax, ay = path[i]
        ex, ey = path[i + 1, 0] - ax, path[i + 1, 1] - ay
        ee = ex * ex + ey * ey
        t = min(max(((px - ax) * ex + (py - ay) * ey) / ee, 0.0), 1.0) if ee > 0.0 else 0.0
        d = np.hypot(px - ax - t * ex, py - ay - t * ey)
        if d < best:
            best, best_i, best_t = d, i, t
    return best, best_i, best_t


def test_closest_point_search_equals_the_hypot_of_every_segment_bit_for_bit():
    rng = np.random.default_rng(5)
    for trial in range(400):
        k = int(rng.integers(1, 120))
        scale = float(rng.choice([1e-3, 0.1, 3.0, 1e160]))
        path = np.cumsum(rng.normal(0.0, scale, (k, 2)), axis=0)
        if trial % 3 == 0:  # planner-like: on a grid, with repeated points and back-and-forth (exact ties)
            path = np.round(path / (0.05 * scale)) * (0.05 * scale)
            path[rng.random(k) < 0.2] = path[0]
            path = np.concatenate([path, path[::-1]])
        points = np.concatenate([rng.normal(0.0, 2.0 * scale, (5, 2)), path[rng.integers(0, len(path), 3)],
                                 [[np.nan, 0.0], [np.inf, 1.0]]])
        distance, segment, param = _closest_on_polyline(points, path)
        for p, (px, py) in enumerate(points):
            with np.errstate(invalid="ignore", over="ignore"):
                expected = _closest_reference(px, py, path)
            assert (distance[p], segment[p], param[p]) == expected or np.isnan(expected[0]) and np.isnan(distance[p])
            assert point_to_path_distance(px, py, path) == distance[p] or np.isnan(distance[p])
