"""The lidar's range noise: a standard normal that is a pure function of (key, beam), with the ziggurat's
tables right and samples distributed as N(0, 1), independent across beams and keys."""

import math

import numpy as np
import pytest
from scipy import stats

from lad.sim import range_noise
from lad.sim.range_noise import gaussians


def test_ziggurat_layers_have_equal_areas_and_meet_the_tail():
    k, w, f = range_noise._K, range_noise._W, range_noise._F
    x = np.append(w * 2.0**52, 0.0)  # (257,) the layers' edges
    assert x[1] == range_noise._R
    assert np.all(np.diff(x[1:]) < 0) and x[256] == 0.0
    areas = x[1:256] * (f[2:257] - f[1:256])  # layer i >= 1: width x[i], from f(x[i]) up to f(x[i + 1])
    np.testing.assert_allclose(areas, range_noise._V, rtol=1e-9)
    tail = math.sqrt(math.pi / 2) * math.erfc(range_noise._R / math.sqrt(2))  # ∫_R^∞ exp(-x²/2)
    assert x[0] * f[1] == pytest.approx(range_noise._V)  # the base strip's rectangle and the tail: one layer
    assert x[1] * f[1] + tail == pytest.approx(range_noise._V, rel=1e-6)
    assert k.dtype == np.uint64 and k[255] == 0  # the top layer always takes the wedge test


def test_samples_are_a_pure_function_of_key_and_beam():
    a = gaussians(12345, 1000)
    np.testing.assert_array_equal(a, gaussians(12345, 1000))
    np.testing.assert_array_equal(a[300:], gaussians(12345, 700, first=300))
    assert not np.array_equal(a, gaussians(12346, 1000))


def test_samples_are_standard_normal():
    z = np.concatenate([gaussians(key, 250_000) for key in (1, 2**63 + 7, 0xDEADBEEF, 42)])  # 10^6
    assert abs(z.mean()) < 0.005 and abs(z.std() - 1.0) < 0.005
    assert stats.kstest(z, "norm").statistic < 0.002  # 1.95/sqrt(n): the 0.1 % critical value
    # Both the tail method (beyond R) and the far tail: counts within 5 standard errors of the normal's.
    for edge in (range_noise._R, 4.0):
        expected = 2 * stats.norm.sf(edge) * len(z)
        assert abs(np.count_nonzero(np.abs(z) > edge) - expected) < 5 * math.sqrt(expected)
    assert abs(stats.skew(z)) < 0.01 and abs(stats.kurtosis(z)) < 0.02


def test_samples_are_uncorrelated_across_beams_and_neighbouring_keys():
    n = 200_000
    a, b = gaussians(7, n), gaussians(8, n)
    assert abs(np.corrcoef(a[:-1], a[1:])[0, 1]) < 0.01  # neighbouring beams
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.01  # the same beam, neighbouring keys
    assert abs(np.corrcoef(a[:-1], b[1:])[0, 1]) < 0.01
