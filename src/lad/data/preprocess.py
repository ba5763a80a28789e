"""The one preprocessing of LAD's inputs, shared by the dataset builder (all frames at once) and a learned
assistant at run time (tick by tick) — thesis §5.2.

Per frame:

1. **valid average**: the 720-channel scan is cut into ``n_channels`` (K, default 72) groups of neighbouring
   channels, group ``j`` centred on the direction ``j * 360° / K`` (channels ``j g - g // 2 ... j g - g // 2 +
   g - 1`` modulo 720, ``g = 720 / K``); a group's value is the mean of its finite readings, or the scanner's
   nominal ``range_max`` when it has none;
2. **invert and normalise**: ``f = (1/r - 1/range_max) / (1/near_range - 1/range_max)`` with ``r`` clipped to
   ``[near_range, range_max]``, so an obstacle at ``near_range`` or closer reads 1 and nothing in range reads 0;
3. the driver's stick ``[linear, angular]`` and the gaze yaw [rad] pass unchanged (float32).

Windows: the sample of frame ``i`` holds frames ``i - T + 1 ... i`` (``T`` = ``window``, default 20 = 2 s at
10 Hz); before the episode's ``T``-th frame the window is padded with its first frame, so a model can assist
from the first tick. :func:`window_indices` is that rule for a whole episode; :class:`RuntimePreprocessor`
applies it tick by tick. Both call :func:`frame_features`, so their features are identical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from lad.core.errors import ConfigError

N_SCAN_CHANNELS = 720


@dataclass(frozen=True, kw_only=True)
class PreprocessConfig:
    """How frames become model inputs.

    Args:
        n_channels: K, scan groups after the valid average; must divide 720.
        window: T, frames per sample (2 s at 10 Hz).
        near_range: [m] the distance that reads 1 after inversion.
    """

    n_channels: int = 72
    window: int = 20
    near_range: float = 0.3  # [m]

    def __post_init__(self) -> None:
        if isinstance(self.n_channels, bool) or not isinstance(self.n_channels, int) or self.n_channels < 1 \
                or N_SCAN_CHANNELS % self.n_channels:
            raise ConfigError("PreprocessConfig", "n_channels", self.n_channels, "a divisor of 720 such as 72")
        if isinstance(self.window, bool) or not isinstance(self.window, int) or self.window < 1:
            raise ConfigError("PreprocessConfig", "window", self.window, "a positive number of frames")
        if not (np.isfinite(self.near_range) and self.near_range > 0):
            raise ConfigError("PreprocessConfig", "near_range", self.near_range, "a positive distance [m]")


def valid_average(scan: np.ndarray, n_channels: int, range_max: float) -> np.ndarray:
    """Valid average of ``scan (..., 720)`` [m] into ``(..., n_channels)`` float64 [m] (see module docstring)."""
    scan = np.asarray(scan)
    rows = _as_rows(scan)
    out = np.empty((len(rows), n_channels))
    _valid_average_rows(rows, n_channels, float(range_max), out)
    return out.reshape(*scan.shape[:-1], n_channels)


def invert_normalise(ranges: np.ndarray, range_max: float, near_range: float) -> np.ndarray:
    """``(1/r - 1/range_max) / (1/near_range - 1/range_max)``, ``r`` clipped to ``[near_range, range_max]``."""
    ranges = np.asarray(ranges, dtype=np.float64)
    out = np.empty(ranges.size)
    _invert_flat(np.ascontiguousarray(ranges).reshape(-1), float(range_max), float(near_range), out)
    return out.reshape(ranges.shape)


def scan_features(scan: np.ndarray, range_max: float, config: PreprocessConfig) -> np.ndarray:
    """Valid average then inversion of ``scan (N, 720)`` [m]: ``(N, K)`` float32 in [0, 1], one fused pass."""
    rows = _as_rows(np.asarray(scan))
    out = np.empty((len(rows), config.n_channels), dtype=np.float32)
    _scan_features_rows(rows, config.n_channels, float(range_max), float(config.near_range), out)
    return out


def frame_features(scan: np.ndarray, driver: np.ndarray, gaze: np.ndarray | None, *, range_max: float,
                   config: PreprocessConfig) -> dict[str, np.ndarray]:
    """Features of frames: ``scan (N, 720)`` [m], ``driver (N, 2)``, ``gaze (N,)`` [rad] or None.

    Returns ``{"scan": (N, K), "driver": (N, 2)[, "gaze": (N, 1)]}``, float32.
    """
    out = {"scan": scan_features(scan, range_max, config),
           "driver": np.asarray(driver, dtype=np.float32).reshape(-1, 2)}
    if gaze is not None:
        out["gaze"] = np.asarray(gaze, dtype=np.float32).reshape(-1, 1)
    return out


# -- kernels ------------------------------------------------------------------------------------------------
# The valid average sums each group's readings (non-finite ones as 0) in the order of numpy's pairwise summation,
# so the features equal those of the plain-numpy formulation bit for bit (tests/data/test_preprocess.py).
def _as_rows(scan: np.ndarray) -> np.ndarray:
    if scan.shape[-1] != N_SCAN_CHANNELS:
        raise ValueError(f"a scan has {N_SCAN_CHANNELS} channels, not {scan.shape[-1]}")
    if scan.dtype not in (np.float32, np.float64):
        scan = scan.astype(np.float64)
    return np.ascontiguousarray(scan).reshape(-1, N_SCAN_CHANNELS)


@nb.njit(cache=True)
def _pairwise_block(values: np.ndarray, start: int, n: int) -> float:
    """numpy's pairwise sum of ``values[start:start + n]`` for ``n <= 128`` (eight running sums)."""
    if n < 8:
        total = 0.0
        for i in range(n):
            total += values[start + i]
        return total
    r0, r1, r2, r3 = values[start], values[start + 1], values[start + 2], values[start + 3]
    r4, r5, r6, r7 = values[start + 4], values[start + 5], values[start + 6], values[start + 7]
    i = 8
    while i < n - n % 8:
        k = start + i
        r0 += values[k]
        r1 += values[k + 1]
        r2 += values[k + 2]
        r3 += values[k + 3]
        r4 += values[k + 4]
        r5 += values[k + 5]
        r6 += values[k + 6]
        r7 += values[k + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        total += values[start + i]
        i += 1
    return total


@nb.njit(cache=True)
def _pairwise_sum(values: np.ndarray, start: int, n: int) -> float:
    """numpy's pairwise sum of ``values[start:start + n]``: blocks of at most 128, halves (multiples of 8) added
    as numpy's recursion adds them — here with an explicit stack (numba's cache and recursion do not mix)."""
    if n <= 128:
        return _pairwise_block(values, start, n)
    starts, sizes, combine = np.empty(64, np.int64), np.empty(64, np.int64), np.empty(64, np.bool_)
    sums = np.empty(64)
    top, depth = 1, 0
    starts[0], sizes[0], combine[0] = start, n, False
    while top:
        top -= 1
        s, m = starts[top], sizes[top]
        if combine[top]:
            depth -= 1
            sums[depth - 1] = sums[depth - 1] + sums[depth]
        elif m <= 128:
            sums[depth] = _pairwise_block(values, s, m)
            depth += 1
        else:
            half = m // 2
            half -= half % 8
            starts[top], sizes[top], combine[top] = s, m, True  # after both halves: left + right
            starts[top + 1], sizes[top + 1], combine[top + 1] = s + half, m - half, False
            starts[top + 2], sizes[top + 2], combine[top + 2] = s, half, False  # the left half first
            top += 3
    return sums[0]


@nb.njit(cache=True)
def _group_means(row: np.ndarray, n_channels: int, range_max: float, group: np.ndarray, out: np.ndarray) -> None:
    """Valid average of one scan ``row (720,)`` into ``out (K,)``; ``group (720 / K,)`` is scratch."""
    size = N_SCAN_CHANNELS // n_channels
    shift = size // 2
    for j in range(n_channels):
        count = 0
        first = j * size - shift
        for i in range(size):
            c = first + i
            if c < 0:
                c += N_SCAN_CHANNELS
            value = np.float64(row[c])
            if np.isfinite(value):
                group[i] = value
                count += 1
            else:
                group[i] = 0.0
        if count == 0:
            out[j] = range_max
        else:
            out[j] = _pairwise_sum(group, 0, size) / count


@nb.njit(cache=True)
def _inverted(r: float, range_max: float, near_range: float) -> float:
    far = 1.0 / range_max
    r = min(max(r, near_range), max(range_max, near_range * (1 + 1e-9)))
    return (1.0 / r - far) / (1.0 / near_range - far)


@nb.njit(cache=True)
def _valid_average_rows(rows, n_channels, range_max, out):
    group = np.empty(N_SCAN_CHANNELS // n_channels)
    for m in range(rows.shape[0]):
        _group_means(rows[m], n_channels, range_max, group, out[m])


@nb.njit(cache=True)
def _invert_flat(ranges, range_max, near_range, out):
    for i in range(ranges.size):
        out[i] = _inverted(ranges[i], range_max, near_range)


@nb.njit(cache=True)
def _scan_features_rows(rows, n_channels, range_max, near_range, out):
    group = np.empty(N_SCAN_CHANNELS // n_channels)
    means = np.empty(n_channels)
    for m in range(rows.shape[0]):
        _group_means(rows[m], n_channels, range_max, group, means)
        for j in range(n_channels):
            out[m, j] = _inverted(means[j], range_max, near_range)


def window_indices(n_frames: int, window: int) -> np.ndarray:
    """``(n_frames, window)`` frame indices of each sample's window, padded with frame 0 at the start."""
    return np.maximum(np.arange(n_frames)[:, None] + np.arange(1 - window, 1)[None, :], 0)


def windows(features: dict[str, np.ndarray], window: int) -> dict[str, np.ndarray]:
    """Each feature ``(N, ...)`` of one episode as windows ``(N, window, ...)``."""
    if not features:
        return {}
    index = window_indices(len(next(iter(features.values()))), window)
    return {name: values[index] for name, values in features.items()}


class RuntimePreprocessor:
    """The preprocessing tick by tick, for a learned assistant driving B wheelchairs at the dataset's rate.

    Call :meth:`reset` at the start of a run, then :meth:`step` once per frame (every 0.1 s); each call returns
    the windows a model reads, equal to the dataset's samples of the same frames.

    Args:
        config: the dataset's preprocessing (``lad dataset info`` shows it).
        range_max: [m] the scan's nominal maximum range.

    Example:
        >>> pre = RuntimePreprocessor(PreprocessConfig(), range_max=30.0)
        >>> pre.reset(1)
        >>> sample = pre.step(np.full((1, 720), np.inf), np.zeros((1, 2)), None)
        >>> sample["scan"].shape, sample["driver"].shape
        ((1, 20, 72), (1, 20, 2))
    """

    def __init__(self, config: PreprocessConfig, *, range_max: float):
        self.config, self.range_max = config, float(range_max)
        self._buffers: dict[str, np.ndarray] = {}
        self._batch = 0

    def reset(self, batch_size: int) -> None:
        """Forget every earlier frame; prepare for ``batch_size`` wheelchairs."""
        self._buffers, self._batch = {}, int(batch_size)

    def step(self, scan: np.ndarray, driver: np.ndarray, gaze: np.ndarray | None) -> dict[str, np.ndarray]:
        """One frame: ``scan (B, 720)`` [m], ``driver (B, 2)`` in [-1, 1], ``gaze (B,)`` [rad] or None.

        Returns windows ``{"scan": (B, T, K), "driver": (B, T, 2)[, "gaze": (B, T, 1)]}`` float32 (a view
        into the buffers: copy it to keep it past the next step).
        """
        features = frame_features(scan, driver, gaze, range_max=self.range_max, config=self.config)
        if not self._buffers:
            # The first frame fills the window, as window_indices pads an episode's start.
            self._buffers = {name: np.repeat(values[:, None], self.config.window, axis=1).copy()
                             for name, values in features.items()}
        else:
            for name, values in features.items():
                buffer = self._buffers[name]
                buffer[:, :-1] = buffer[:, 1:]
                buffer[:, -1] = values
        return self._buffers
