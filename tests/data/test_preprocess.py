"""The numba preprocessing kernel equals the plain-numpy formulation of the valid average and inversion bit for
bit, on random scans with inf and nan, for every group size and both scan dtypes."""

from __future__ import annotations

import numpy as np
import pytest

from lad.data.preprocess import PreprocessConfig, frame_features, invert_normalise, valid_average


def _numpy_valid_average(scan, n_channels, range_max):
    group = 720 // n_channels
    shifted = np.roll(np.asarray(scan, dtype=np.float64), group // 2, axis=-1)
    grouped = shifted.reshape(*shifted.shape[:-1], n_channels, group)
    valid = np.isfinite(grouped)
    count = valid.sum(axis=-1)
    total = np.where(valid, grouped, 0.0).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), range_max)


def _numpy_invert(ranges, range_max, near_range):
    far = 1.0 / range_max
    r = np.clip(ranges, near_range, max(range_max, near_range * (1 + 1e-9)))
    return (1.0 / r - far) / (1.0 / near_range - far)


def _scans(rng, n, dtype):
    scan = (rng.exponential(5.0, size=(n, 720)) * 10.0 ** rng.uniform(-3, 2, size=(n, 720))).astype(dtype)
    scan[rng.random(scan.shape) < 0.3] = np.inf
    scan[rng.random(scan.shape) < 0.1] = np.nan
    scan[0] = np.inf  # a frame that sees nothing
    return scan


@pytest.mark.parametrize("n_channels", [720, 144, 72, 48, 10, 5, 1])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_kernel_equals_numpy(n_channels, dtype):
    rng = np.random.default_rng(n_channels)
    scan = _scans(rng, 60, dtype)
    range_max, config = 30.0, PreprocessConfig(n_channels=n_channels)
    reference = _numpy_valid_average(scan, n_channels, range_max)
    np.testing.assert_array_equal(valid_average(scan, n_channels, range_max), reference)
    expected = _numpy_invert(reference, range_max, config.near_range).astype(np.float32)
    features = frame_features(scan, np.zeros((60, 2)), None, range_max=range_max, config=config)
    np.testing.assert_array_equal(features["scan"], expected)


def test_inversion_equals_numpy_with_infinite_range():
    r = np.concatenate([np.linspace(0.0, 50.0, 101), [np.inf]])
    for range_max in (10.0, np.inf, 0.2):
        np.testing.assert_array_equal(invert_normalise(r, range_max, 0.3), _numpy_invert(r, range_max, 0.3))
