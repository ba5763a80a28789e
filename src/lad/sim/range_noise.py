"""Gaussian range noise drawn inside the lidar kernel: a standard normal for every (key, beam) pair.

Drawn with numpy's ``Generator.standard_normal``, the noise of the 1,503 beams of ARTA's three scanners would
be drawn for every beam whether it returned or not. Instead, each call
takes one 64-bit key per wheelchair from the run's Generator (``rng.bit_generator.random_raw(B)``), and the
noise of beam column ``u`` is :func:`gaussian` ``(key, u)``: a pure function of the pair, computed in the cast's
loop only for the beams that return. So the noise stays seeded by the run, and a
beam's noise does not depend on the scene (which beams return) or on the other beams.

How a sample is made:

- **bits**: the ``u``-th output of SplitMix64 (Steele, Lea and Flood 2014) keyed by ``key``, i.e. its finaliser
  :func:`mix64` of ``key + (u + 1) * golden``; the rare rejections continue a SplitMix64 stream seeded from the
  rejected word;
- **normal**: the 256-layer ziggurat of Marsaglia and Tsang (2000) on those 64 bits (8 for the layer, one for the
  sign, 52 for the abscissa), with its tables built here from the method's constants; about 99 % of samples
  take one word and a comparison.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["gaussian", "gaussians", "mix64"]

_R = 3.6541528853610088  # where the 256-layer ziggurat's tail begins
_V = 0.00492867323399  # the area of each layer (and of the base strip with the tail)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)  # SplitMix64's increment
_MANTISSA = np.uint64((1 << 52) - 1)
_TO_UNIT = 1.0 / 9007199254740992.0  # 2**-53


def _ziggurat_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(k (256,) uint64, w (256,), f (257,))``: for layer ``i``, accept the 52-bit abscissa ``a`` outright when
    ``a < k[i]``; its value is ``a * w[i]``; ``f[i]`` is the density ``exp(-x²/2)`` at the layer's edge ``x[i]``
    (``x[0]`` the base strip's width, ``x[1] = R``, ``x[256] = 0``)."""
    density = lambda x: math.exp(-0.5 * x * x)  # noqa: E731 (unnormalised)
    x = np.zeros(257)
    x[0], x[1] = _V / density(_R), _R
    for i in range(1, 255):
        x[i + 1] = math.sqrt(-2.0 * math.log(_V / x[i] + density(x[i])))
    scale = float(1 << 52)
    k = np.floor(scale * x[1:] / x[:-1]).astype(np.uint64)
    return k, x[:-1] / scale, np.exp(-0.5 * x * x)


_K, _W, _F = _ziggurat_tables()
for _table in (_K, _W, _F):
    _table.flags.writeable = False


@nb.njit(cache=True, inline="always")
def mix64(z):
    """SplitMix64's finaliser: a bijection of uint64 whose output bits all depend on every input bit."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@nb.njit(cache=True, inline="always")
def _layer(word):
    """One word's ziggurat draw: its layer (the low 8 bits), its sign (bit 8), ``|x|`` from the top 55 bits, and
    whether ``x`` lies inside the layer's sure rectangle (then it is the sample)."""
    index = np.intp(word & np.uint64(0xFF))
    negative = (word >> np.uint64(8)) & np.uint64(1) != np.uint64(0)
    a = (word >> np.uint64(9)) & _MANTISSA
    return index, negative, a < _K[index], float(a) * _W[index]


@nb.njit(cache=True)
def _rejected(bits, index, negative, x):
    """The ziggurat's slow path for a word that fell outside layer ``index``'s sure rectangle: the wedge test,
    or the tail beyond R, drawing further words from a SplitMix64 stream seeded by ``bits``."""
    state = bits
    while True:
        if index == 0:
            while True:  # the tail beyond R, exactly: Marsaglia's exponential method
                state += _GOLDEN
                u1 = (float(mix64(state) >> np.uint64(11)) + 0.5) * _TO_UNIT
                state += _GOLDEN
                u2 = (float(mix64(state) >> np.uint64(11)) + 0.5) * _TO_UNIT
                xx = -math.log(u1) / _R
                if -2.0 * math.log(u2) > xx * xx:
                    return -(_R + xx) if negative else _R + xx
        state += _GOLDEN
        u = float(mix64(state) >> np.uint64(11)) * _TO_UNIT
        if _F[index + 1] + u * (_F[index] - _F[index + 1]) < math.exp(-0.5 * x * x):
            return -x if negative else x
        # Outside the wedge: a fresh word, as from the top.
        state += _GOLDEN
        index, negative, sure, x = _layer(mix64(state))
        if sure:
            return -x if negative else x


@nb.njit(cache=True, inline="always")
def gaussian(key, u):
    """A standard normal sample, a pure function of ``key`` (uint64) and ``u`` (a non-negative int)."""
    word = mix64(key + (np.uint64(u) + np.uint64(1)) * _GOLDEN)
    index, negative, sure, x = _layer(word)
    if sure:
        return -x if negative else x
    return _rejected(word, index, negative, x)


@nb.njit(cache=True)
def _fill(key, first, out):
    for i in range(out.shape[0]):
        out[i] = gaussian(key, first + i)


def gaussians(key: int, n: int, first: int = 0) -> np.ndarray:
    """``(n,)`` standard normals ``gaussian(key, u)`` for ``u = first … first + n - 1`` (for tests and plots)."""
    out = np.empty(int(n))
    _fill(np.uint64(key), int(first), out)
    return out
