"""Two-dimensional improved Perlin noise (Perlin 2002), compatible with the ``noise`` package's ``pnoise2``.

The disabilities of thesis §5.1.1 are distortion maps drawn from ``noise.pnoise2`` (the C package ``noise``,
one octave, lacunarity 2, persistence 0.5), with the noise ``base`` as the disability's seed. That package needs
a C compiler, ships no wheels, and for larger ``base`` values reads past the end of its 512-entry permutation
table (undefined behaviour). This module is our own implementation of the published algorithm:

1. the lattice cell of ``(x, y)`` is ``i = floor(fmod(x, repeatx))``, ``j = floor(fmod(y, repeaty))``; its far
   corner ``(fmod(i + 1, repeatx), fmod(j + 1, repeaty))``, so the noise tiles every ``repeatx`` × ``repeaty``
   over non-negative coordinates (a negative cell index is wrapped modulo 256 instead, as in ``noise``);
2. each corner ``(a, b)`` is hashed through Perlin's reference permutation ``P`` of 0..255, with ``base`` added
   to both coordinates: ``h = P[P[P[a + base] + b + base]]`` (the 3-D hash of the z = 0 plane);
3. ``h & 15`` picks the corner's gradient from sixteen 2-D directions (the z = 0 slice of the twelve cube-edge
   gradients plus four repeats, ordered as ``noise`` orders them — matched by probing its output near lattice
   points, where the noise equals the corner's gradient dotted with the offset);
4. the four gradient ramps are blended with the quintic fade ``6t⁵ − 15t⁴ + 10t³`` of the fractional offsets
   ``x − floor(x)``, ``y − floor(y)``;
5. with ``octaves > 1``, octave ``k`` is sampled at frequency ``lacunarity**k`` (its repeat scaled alike) with
   weight ``persistence**k``, and the sum is divided by the sum of the weights.

Where the C code stays inside its table, every index is below 512 and ``P`` repeated twice reads the same as
``P[index mod 256]``; we *define* every index modulo 256, so ``pnoise2`` is the same function wherever ``noise``
is well defined and is defined for every integer ``base`` (``base`` and ``base + 256`` give the same noise).
The C code works in float32; this one in float64, so the two agree to about 1e-7.

Example:
    >>> float(pnoise2(0.5, 0.5))
    -0.125
    >>> pnoise2(np.zeros(3), np.arange(3.0)).tolist()  # zero on the integer lattice
    [0.0, 0.0, 0.0]
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from lad.core.errors import ConfigError

# Ken Perlin's reference permutation of 0..255 ("Improving Noise", SIGGRAPH 2002).
PERMUTATION = np.array([
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30, 69, 142, 8, 99, 37,
    240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219, 203, 117, 35, 11, 32, 57, 177,
    33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175, 74, 165, 71, 134, 139, 48, 27, 166, 77, 146,
    158, 231, 83, 111, 229, 122, 60, 211, 133, 230, 220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25,
    63, 161, 1, 216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188, 159, 86, 164, 100,
    109, 198, 173, 186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212, 207, 206,
    59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170, 213, 119, 248, 152, 2, 44, 154, 163, 70, 221, 153,
    101, 155, 167, 43, 172, 9, 129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104, 218,
    246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162, 241, 81, 51, 145, 235, 249, 14, 239, 107,
    49, 192, 214, 31, 181, 199, 106, 157, 184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205,
    93, 222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180,
], dtype=np.int64)  # (256,)
PERMUTATION.flags.writeable = False

# Corner gradients (x, y) by hash & 15: the z = 0 slice of the 3-D improved-noise gradients.
GRADIENTS = np.array([
    (1, 1), (-1, 1), (1, -1), (-1, -1), (1, 0), (-1, 0), (1, 0), (-1, 0),
    (0, 1), (0, -1), (0, 1), (0, -1), (1, 0), (-1, 0), (0, -1), (0, 1),
], dtype=np.float64)  # (16, 2)
GRADIENTS.flags.writeable = False

DEFAULT_REPEAT = 1024.0  # the ``noise`` package's default period of the lattice, in noise units


@nb.njit(cache=True, inline="always")
def _corner(perm: np.ndarray, grads: np.ndarray, a: int, b: int, base: int, dx: float, dy: float) -> float:
    """Gradient ramp of lattice corner ``(a, b)`` (already wrapped to 0..255) at offset ``(dx, dy)`` from it."""
    h = perm[(perm[(perm[(a + base) & 255] + b + base) & 255]) & 255] & 15
    return grads[h, 0] * dx + grads[h, 1] * dy


@nb.njit(cache=True, inline="always")
def _fade(t: float) -> float:
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


@nb.njit(cache=True)
def _noise2_one(perm: np.ndarray, grads: np.ndarray, x: float, y: float, repeatx: float, repeaty: float,
                base: int) -> float:
    """One octave of improved noise at ``(x, y)``; ``base`` in 0..255."""
    i = int(math.floor(np.fmod(x, repeatx)))
    j = int(math.floor(np.fmod(y, repeaty)))
    i1 = int(np.fmod(i + 1, repeatx)) & 255
    j1 = int(np.fmod(j + 1, repeaty)) & 255
    i &= 255
    j &= 255
    fx = x - math.floor(x)
    fy = y - math.floor(y)
    u = _fade(fx)
    v = _fade(fy)
    n00 = _corner(perm, grads, i, j, base, fx, fy)
    n10 = _corner(perm, grads, i1, j, base, fx - 1.0, fy)
    n01 = _corner(perm, grads, i, j1, base, fx, fy - 1.0)
    n11 = _corner(perm, grads, i1, j1, base, fx - 1.0, fy - 1.0)
    bottom = n00 + u * (n10 - n00)
    top = n01 + u * (n11 - n01)
    return bottom + v * (top - bottom)


@nb.njit(cache=True)
def _pnoise2_kernel(perm: np.ndarray, grads: np.ndarray, xs: np.ndarray, ys: np.ndarray, octaves: int,
                    persistence: float, lacunarity: float, repeatx: float, repeaty: float,
                    base: int) -> np.ndarray:
    """Fractal sum of ``octaves`` octaves at points ``xs``, ``ys`` (N,); returns (N,)."""
    out = np.empty(xs.shape[0])
    for k in range(xs.shape[0]):
        if octaves == 1:
            out[k] = _noise2_one(perm, grads, xs[k], ys[k], repeatx, repeaty, base)
            continue
        total = 0.0
        weight_sum = 0.0
        frequency = 1.0
        weight = 1.0
        for _ in range(octaves):
            total += weight * _noise2_one(perm, grads, xs[k] * frequency, ys[k] * frequency,
                                          repeatx * frequency, repeaty * frequency, base)
            weight_sum += weight
            frequency *= lacunarity
            weight *= persistence
        out[k] = total / weight_sum
    return out


def pnoise2(x, y, *, octaves: int = 1, persistence: float = 0.5, lacunarity: float = 2.0,
            repeatx: float = DEFAULT_REPEAT, repeaty: float = DEFAULT_REPEAT, base: int = 0):
    """Improved Perlin noise at points ``(x, y)``, the same function as ``noise.pnoise2`` (see module docs).

    Args:
        x: first coordinate(s), any shape broadcastable with ``y``, in noise units (one lattice cell = 1).
        y: second coordinate(s).
        octaves: number of octaves summed (≥ 1); the thesis uses 1.
        persistence: weight of each octave relative to the previous one.
        lacunarity: frequency of each octave relative to the previous one.
        repeatx: period of the noise along x (a positive number of lattice cells).
        repeaty: period of the noise along y.
        base: the seed: any integer; only ``base mod 256`` matters.

    Returns:
        A float for scalar inputs, otherwise an array of the broadcast shape; values lie in about [-1, 1] and are
        0 at every integer lattice point.

    Raises:
        ConfigError: for ``octaves < 1``, a non-positive repeat or a non-integer base.
    """
    if int(octaves) != octaves or octaves < 1:
        raise ConfigError("pnoise2", "octaves", octaves, "a positive integer")
    for name, value in (("repeatx", repeatx), ("repeaty", repeaty)):
        if not (math.isfinite(value) and value >= 1.0):
            raise ConfigError("pnoise2", name, value, "a finite period of at least 1 lattice cell")
    if isinstance(base, bool) or int(base) != base:
        raise ConfigError("pnoise2", "base", base, "an integer seed")
    xa, ya = np.broadcast_arrays(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64))
    values = _pnoise2_kernel(PERMUTATION, GRADIENTS, np.ascontiguousarray(xa).ravel(),
                             np.ascontiguousarray(ya).ravel(), int(octaves), float(persistence),
                             float(lacunarity), float(repeatx), float(repeaty), int(base) % 256)
    if xa.ndim == 0:
        return float(values[0])
    return values.reshape(xa.shape)
