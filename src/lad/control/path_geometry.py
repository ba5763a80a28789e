"""Geometry of planned paths: polylines ``(K, 2)`` [m] in the map frame, first point near the robot.

These serve the driver (where along the plan am I), the instructor (move a stuck wheelchair to the closest
point on the plan past the obstacle) and the evaluation (mean distance from the current planned path).

Example:
    >>> path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    >>> float(path_length(path))
    3.0
    >>> distance_to_path(np.array([[1.0, 0.5], [3.0, 1.0]]), path).tolist()
    [0.5, 1.0]
    >>> point_along_path(path, 2.5).tolist()
    [2.0, 0.5]
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from lad.core.errors import ConfigError

_FLOAT64 = np.dtype(np.float64)  # ``dtype == _FLOAT64`` costs half of ``dtype == np.float64`` (no conversion)


def _checked_path(path) -> np.ndarray:
    if not (type(path) is np.ndarray and path.dtype == _FLOAT64):
        path = np.asarray(path, dtype=np.float64)
    shape = path.shape
    if len(shape) != 2 or shape[1] != 2 or shape[0] == 0:
        raise ConfigError("path", "shape", path.shape, "a polyline (K, 2) of K >= 1 map-frame points [m]")
    return path


def path_length(path: np.ndarray) -> float:
    """[m] length of a polyline ``(K, 2)``."""
    path = _checked_path(path)
    return float(np.sum(np.hypot(*np.diff(path, axis=0).T))) if len(path) > 1 else 0.0


def cumulative_length(path: np.ndarray) -> np.ndarray:
    """[m] arc length at each vertex of a polyline ``(K, 2)``, shape ``(K,)``, starting at 0."""
    return _cumulative_length(np.ascontiguousarray(_checked_path(path)))


@nb.njit(cache=True)
def _cumulative_length(path):
    """Kernel of :func:`cumulative_length`: the running sum of the segments' ``hypot``, as ``np.cumsum`` adds
    them (one after the other), without numpy's per-call cost on the few hundred points of a plan."""
    out = np.empty(path.shape[0])
    out[0] = 0.0
    total = 0.0
    for i in range(1, path.shape[0]):
        total += math.hypot(path[i, 0] - path[i - 1, 0], path[i, 1] - path[i - 1, 1])
        out[i] = total
    return out


#: A squared distance this much (relative) above the smallest one cannot round to the smallest distance: d² and
#: hypot are each within two ulps of exact.
_NEAR_TIE = 1e-12
_TINY_SQUARE = 1e-290  # [m²] below this d² loses its relative precision (subnormal squares of ~1e-145 m)


@nb.njit(cache=True, inline="always")
def _offset_to_segment(px: float, py: float, path: np.ndarray, i: int):
    """``(dx, dy, t)``: ``(px, py)`` minus its closest point on segment ``i`` of ``path``, at parameter ``t``."""
    ax, ay = path[i, 0], path[i, 1]
    ex, ey = path[i + 1, 0] - ax, path[i + 1, 1] - ay
    ee = ex * ex + ey * ey
    t = 0.0
    if ee > 0.0:
        t = min(max(((px - ax) * ex + (py - ay) * ey) / ee, 0.0), 1.0)
    return px - ax - t * ex, py - ay - t * ey, t


@nb.njit(cache=True, inline="always")
def _closest_one(px: float, py: float, path: np.ndarray):
    """Distance [m], segment index and parameter ``t`` in [0, 1] of the point of ``path`` closest to ``(px, py)``.

    The least ``hypot`` over ``path[0]`` and the segments, the earliest on a tie. ``hypot`` costs several times
    the rest of a segment's test and the driver asks this every tick of a few hundred segments, so a first
    pass finds the squared distances, and the second takes ``hypot`` only of the segments whose squared
    distance is within rounding of the smallest (the others cannot be the least, nor tie with it): the same
    result.
    """
    best = np.hypot(px - path[0, 0], py - path[0, 1])
    best_i, best_t = 0, 0.0
    smallest = np.inf
    squares = np.empty(max(path.shape[0] - 1, 0))
    for i in range(path.shape[0] - 1):
        dx, dy, _ = _offset_to_segment(px, py, path, i)
        d2 = dx * dx + dy * dy
        squares[i] = d2
        if d2 < smallest:  # (never true for nan)
            smallest = d2
    limit = smallest * (1.0 + _NEAR_TIE) + _TINY_SQUARE  # inf when every square overflows: all are compared
    for i in range(path.shape[0] - 1):
        if squares[i] <= limit:
            dx, dy, t = _offset_to_segment(px, py, path, i)
            d = np.hypot(dx, dy)
            if d < best:
                best, best_i, best_t = d, i, t
    return best, best_i, best_t


@nb.njit(cache=True)
def _closest_on_polyline(points: np.ndarray, path: np.ndarray):
    """For each point ``(N, 2)``: distance [m], segment index and parameter ``t`` in [0, 1] of its closest point."""
    n = points.shape[0]
    distance = np.empty(n)
    segment = np.zeros(n, dtype=np.int64)
    param = np.zeros(n)
    for p in range(n):
        distance[p], segment[p], param[p] = _closest_one(points[p, 0], points[p, 1], path)
    return distance, segment, param


@nb.njit(cache=True)
def _distance_to_polyline(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The distances ``(N,)`` [m] of :func:`_closest_on_polyline` alone."""
    distance = np.empty(points.shape[0])
    for p in range(points.shape[0]):
        distance[p] = _closest_one(points[p, 0], points[p, 1], path)[0]
    return distance


def _points(points) -> np.ndarray:
    if type(points) is np.ndarray and points.dtype == np.float64 and points.ndim == 2:
        return points
    return np.atleast_2d(np.asarray(points, dtype=np.float64))


def distance_to_path(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Exact Euclidean distance [m] from each point ``(N, 2)`` to a polyline ``(K, 2)``, shape ``(N,)``.

    A single-point path is a point. ``O(N K)`` in a compiled loop, without ``(N, K)`` temporaries.
    """
    path = _checked_path(path)
    points = _points(points)
    if points.shape[1] != 2:
        raise ConfigError("distance_to_path", "points", points.shape, "map-frame points (N, 2) [m]")
    return _distance_to_polyline(np.ascontiguousarray(points), np.ascontiguousarray(path))


@nb.njit(cache=True)
def _point_to_polyline(px: float, py: float, path: np.ndarray) -> float:
    return _closest_one(px, py, path)[0]


def point_to_path_distance(x: float, y: float, path: np.ndarray) -> float:
    """[m] from one point ``(x, y)`` to a polyline ``(K, 2)``: :func:`distance_to_path` for a single point,
    without building a ``(1, 2)`` array (the driver asks it every tick)."""
    return _point_to_polyline(float(x), float(y), _checked_path(path))


def closest_point_on_path(point: np.ndarray, path: np.ndarray) -> tuple[int, np.ndarray, float]:
    """The point of a polyline ``(K, 2)`` closest to ``point`` ``(2,)``.

    Returns:
        ``(index, closest, arc_length)``: the closest point lies on the segment from ``path[index]`` to
        ``path[index + 1]`` (index 0 for a single-point path), ``closest`` ``(2,)`` [m] is that point and
        ``arc_length`` [m] its distance along the path from ``path[0]``. Ties go to the earliest segment.
    """
    path = _checked_path(path)
    point = np.asarray(point, dtype=np.float64).reshape(1, 2)
    _, segment, param = _closest_on_polyline(point, np.ascontiguousarray(path))
    i, t = int(segment[0]), float(param[0])
    if len(path) == 1:
        return 0, path[0].copy(), 0.0
    closest = path[i] + t * (path[i + 1] - path[i])
    arc = float(cumulative_length(path)[i] + t * np.hypot(*(path[i + 1] - path[i])))
    return i, closest, arc


def point_along_path(path: np.ndarray, arc_length: float) -> np.ndarray:
    """The point ``(2,)`` [m] at ``arc_length`` [m] along a polyline ``(K, 2)``, clamped to its ends."""
    path = _checked_path(path)
    along = cumulative_length(path)
    s = float(np.clip(arc_length, 0.0, along[-1]))
    i = int(np.clip(np.searchsorted(along, s, side="right") - 1, 0, max(len(path) - 2, 0)))
    if len(path) == 1 or along[i + 1] <= along[i]:
        return path[i].copy()
    t = (s - along[i]) / (along[i + 1] - along[i])
    return path[i] + t * (path[i + 1] - path[i])


def resample_path(path: np.ndarray, spacing: float) -> np.ndarray:
    """Insert points so that consecutive points of ``path`` ``(K, 2)`` are at most ``spacing`` [m] apart.

    Every vertex is kept and each segment is cut into equal pieces, so the polyline's shape is unchanged.
    """
    path = _checked_path(path)
    if not spacing > 0.0:
        raise ConfigError("resample_path", "spacing", spacing, "a positive distance in metres")
    if len(path) < 2:
        return path.copy()
    return resample_kernel(np.ascontiguousarray(path), float(spacing))


@nb.njit(cache=True)
def resample_kernel(path: np.ndarray, spacing: float) -> np.ndarray:
    """Kernel of :func:`resample_path` for ``K >= 2``: segment ``i`` cut into ``max(1, ceil(length / spacing))``
    pieces at ``path[i] + (j / n) * (path[i + 1] - path[i])``, with the arithmetic of ``np.linspace``."""
    k = path.shape[0]
    pieces = np.empty(k - 1, dtype=np.int64)
    total = 1
    for i in range(k - 1):
        length = np.hypot(path[i + 1, 0] - path[i, 0], path[i + 1, 1] - path[i, 1])
        pieces[i] = max(1, int(math.ceil(length / spacing - 1e-9)))
        total += pieces[i]
    out = np.empty((total, 2))
    row = 0
    for i in range(k - 1):
        ax, ay = path[i, 0], path[i, 1]
        dx, dy = path[i + 1, 0] - ax, path[i + 1, 1] - ay
        step = 1.0 / pieces[i]
        for j in range(pieces[i]):
            t = j * step
            out[row, 0] = ax + t * dx
            out[row, 1] = ay + t * dy
            row += 1
    out[row, 0], out[row, 1] = path[k - 1, 0], path[k - 1, 1]
    return out
