"""Our Perlin noise: the ``noise`` package's ``pnoise2`` where that is defined, and a proper noise everywhere."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lad.agents.perlin import PERMUTATION, pnoise2
from lad.core.errors import ConfigError

# The C code works in float32: its fractional offsets and fade polynomial carry a few 1e-7 of rounding.
C_FLOAT32_TOLERANCE = 2e-6


def _c_stays_in_table(x: float, y: float, base: int, repeat: float = 1024.0) -> bool:
    """Whether noise.pnoise2 (one octave) reads only inside its 512-entry table at (x, y) for this base."""
    table = np.concatenate([PERMUTATION, PERMUTATION])
    i, j = math.floor(math.fmod(x, repeat)), math.floor(math.fmod(y, repeat))
    for a in (i & 255, int(math.fmod(i + 1, repeat)) & 255):
        if a + base > 511:
            return False
        for b in (j & 255, int(math.fmod(j + 1, repeat)) & 255):
            if table[a + base] + b + base > 511:
                return False
    return True


def _float32_points(n: int, half_width: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    # Inputs exactly representable in float32, so both sides start from the same point.
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-half_width, half_width, size=(2, n)).astype(np.float32).astype(np.float64)
    return xy[0], xy[1]


@pytest.mark.parametrize("base", [0, 1, 2, 3, 5, 7])
@pytest.mark.parametrize("octaves", [1, 3])
def test_matches_the_noise_package_on_a_grid(base, octaves):
    noise = pytest.importorskip("noise")
    axis = np.linspace(-2.5, 2.5, 41).astype(np.float32).astype(np.float64)
    x, y = (a.ravel() for a in np.meshgrid(axis, axis))
    jx, jy = _float32_points(800, 3.0, base)
    x, y = np.concatenate([x, jx]), np.concatenate([y, jy])
    assert all(_c_stays_in_table(a, b, base) for a, b in zip(x, y, strict=True))
    ours = pnoise2(x, y, octaves=octaves, base=base)
    theirs = np.array([noise.pnoise2(a, b, octaves=octaves, base=base) for a, b in zip(x, y, strict=True)])
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=C_FLOAT32_TOLERANCE)
    assert np.std(theirs) > 0.1  # a real comparison, not of zeros


@pytest.mark.parametrize("base", [50, 200])
def test_matches_the_noise_package_where_a_large_base_stays_in_its_table(base):
    noise = pytest.importorskip("noise")
    x, y = _float32_points(3000, 2.0, base)
    inside = np.array([_c_stays_in_table(a, b, base) for a, b in zip(x, y, strict=True)])
    assert 0.2 < inside.mean() < 1.0  # the C code does read past its table for the others
    ours = pnoise2(x[inside], y[inside], base=base)
    theirs = np.array([noise.pnoise2(a, b, base=base) for a, b in zip(x[inside], y[inside], strict=True)])
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=C_FLOAT32_TOLERANCE)


def test_matches_the_noise_package_with_a_short_repeat():
    noise = pytest.importorskip("noise")
    x, y = _float32_points(1000, 6.0, 11)
    ours = pnoise2(x, y, repeatx=3, repeaty=2, base=1)
    theirs = np.array([noise.pnoise2(a, b, repeatx=3, repeaty=2, base=1) for a, b in zip(x, y, strict=True)])
    np.testing.assert_allclose(ours, theirs, rtol=0, atol=C_FLOAT32_TOLERANCE)


def test_zero_on_the_integer_lattice():
    i, j = np.meshgrid(np.arange(-5, 6), np.arange(-5, 6))
    for base in (0, 3, 1000):
        assert np.all(pnoise2(i.astype(float), j.astype(float), base=base) == 0.0)


@settings(max_examples=60, deadline=None)
@given(st.floats(-20, 20), st.floats(-20, 20), st.integers(0, 10_000))
def test_continuous(x, y, base):
    # The gradients have length ≤ √2 and the fade is smooth, so the noise is Lipschitz with a small constant.
    h = 1e-4
    here = pnoise2(x, y, base=base)
    for dx, dy in ((h, 0.0), (0.0, h), (-h, h)):
        assert abs(pnoise2(x + dx, y + dy, base=base) - here) < 4.0 * h


def test_range_is_about_plus_minus_one_and_used():
    x, y = _float32_points(50_000, 30.0, 0)
    for base in (0, 77, 255, 4321):
        values = pnoise2(x, y, base=base)
        assert np.max(np.abs(values)) <= 1.0
        assert np.max(values) > 0.5 and np.min(values) < -0.5
        assert abs(np.mean(values)) < 0.02


def test_deterministic_and_defined_for_every_base():
    x, y = _float32_points(500, 3.0, 1)
    for base in (0, 9, 300, 10**12, -7):
        first = pnoise2(x, y, base=base)
        assert np.all(np.isfinite(first)) and np.array_equal(first, pnoise2(x, y, base=base))
    # Only base mod 256 matters: the table is read modulo 256.
    assert np.array_equal(pnoise2(x, y, base=300), pnoise2(x, y, base=44))
    assert np.array_equal(pnoise2(x, y, base=-7), pnoise2(x, y, base=249))


def test_different_bases_give_different_noise():
    x, y = _float32_points(2000, 2.0, 2)
    maps = np.stack([pnoise2(x, y, base=b) for b in range(12)])
    for a in range(12):
        for b in range(a + 1, 12):
            assert np.sqrt(np.mean((maps[a] - maps[b]) ** 2)) > 0.05, (a, b)


def test_repeats_with_its_period_over_non_negative_coordinates():
    # As in the C code, the period holds on each side of 0 (a negative cell index wraps modulo 256 instead).
    x, y = _float32_points(500, 4.0, 3)
    x, y = np.abs(x), np.abs(y)
    np.testing.assert_allclose(pnoise2(x + 4.0, y + 6.0, repeatx=4, repeaty=3, base=5),
                               pnoise2(x, y, repeatx=4, repeaty=3, base=5), atol=1e-12)


def test_shapes_and_scalars():
    assert isinstance(pnoise2(0.3, 0.4), float)
    assert pnoise2(np.zeros((3, 4)), 0.25).shape == (3, 4)
    assert pnoise2(np.zeros((3, 1)), np.zeros((1, 5)) + 0.5).shape == (3, 5)


@pytest.mark.parametrize("kwargs", [{"octaves": 0}, {"repeatx": 0.0}, {"repeaty": float("nan")}, {"base": 1.5}])
def test_rejects_bad_parameters(kwargs):
    with pytest.raises(ConfigError):
        pnoise2(0.1, 0.2, **kwargs)
