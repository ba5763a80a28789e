"""Occupancy grids derived from exact obstacle geometry, and their Euclidean distance fields.

The grid follows ``nav_msgs/OccupancyGrid``: cell ``(row, col)`` covers
``[origin + col * res, origin + (col + 1) * res) x [origin + row * res, ...)`` in the grid frame, row 0 at the
bottom (smallest y). ``origin`` is the pose of the lower-left corner of cell (0, 0) in the map frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numba as nb
import numpy as np
from scipy import ndimage

from lad.core.errors import MapError
from lad.core.types import Pose2D

FREE = 0
OCCUPIED = 100
UNKNOWN = -1

_INT_MIN = -(2**63)  # what numpy's float -> int64 cast gives for nan, inf and out-of-range values (x86)


# Kernels of the frame conversions: the arithmetic of the numpy expressions they replace, one point at a time
# (a plan converts a few points per call, where numpy's call overhead would outweigh the arithmetic).

@nb.njit(cache=True)
def map_to_grid_kernel(points, ox, oy, c, s, resolution):
    out = np.empty((points.shape[0], 2))
    for i in range(points.shape[0]):
        px, py = points[i, 0] - ox, points[i, 1] - oy
        out[i, 0] = (c * px + s * py) / resolution
        out[i, 1] = (-s * px + c * py) / resolution
    return out


@nb.njit(cache=True)
def grid_to_map_kernel(cols_rows, ox, oy, c, s, resolution):
    out = np.empty((cols_rows.shape[0], 2))
    for i in range(cols_rows.shape[0]):
        lx, ly = cols_rows[i, 0] * resolution, cols_rows[i, 1] * resolution
        out[i, 0] = c * lx - s * ly + ox
        out[i, 1] = s * lx + c * ly + oy
    return out


@nb.njit(cache=True, inline="always")
def _floor_to_int(x):
    """``np.floor(x).astype(np.int64)``, including its value for nan, inf and out-of-range ``x``."""
    if not math.isfinite(x):
        return _INT_MIN
    f = math.floor(x)
    return int(f) if -9.223372036854775808e18 <= f < 9.223372036854775808e18 else _INT_MIN


@nb.njit(cache=True, inline="always")
def cell_at(x, y, ox, oy, c, s, resolution, h, w):
    """The cell ``(row, col, inside)`` of the map point ``(x, y)`` [m] on an ``h`` × ``w`` grid whose frame is
    ``(ox, oy)`` [m], ``cos`` / ``sin`` of its yaw and ``resolution`` [m]; a point off the grid gets the nearest
    edge cell (``inside`` False). For numba kernels, one point at a time."""
    px, py = x - ox, y - oy
    col = _floor_to_int((c * px + s * py) / resolution)
    row = _floor_to_int((-s * px + c * py) / resolution)
    inside = (col >= 0) & (col < w) & (row >= 0) & (row < h)
    return min(max(row, 0), h - 1), min(max(col, 0), w - 1), inside


@nb.njit(cache=True)
def _cell_of(points, ox, oy, c, s, resolution, h, w):
    n = points.shape[0]
    rows, cols, inside = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64), np.empty(n, dtype=np.bool_)
    for i in range(n):
        rows[i], cols[i], inside[i] = cell_at(points[i, 0], points[i, 1], ox, oy, c, s, resolution, h, w)
    return rows, cols, inside


def _points_2d(points) -> np.ndarray | None:
    """Points as a C-contiguous float64 ``(N, 2)`` array, or None when they are not of that shape."""
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))
    return np.ascontiguousarray(p) if p.ndim == 2 and p.shape[1] == 2 else None


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A 2-D occupancy grid: ``occupancy (H, W) int8`` with 0 free, 100 occupied, -1 unknown."""

    occupancy: np.ndarray  # (H, W) int8, row 0 at the bottom
    resolution: float  # [m / cell]
    origin: Pose2D = field(default_factory=lambda: Pose2D(0.0, 0.0, 0.0))  # lower-left corner, map frame

    def __post_init__(self) -> None:
        occ = np.asarray(self.occupancy)
        if occ.ndim != 2 or occ.size == 0:
            raise MapError("OccupancyGrid", "occupancy", occ.shape, "a non-empty 2-D array (H, W)")
        if not (np.isfinite(self.resolution) and self.resolution > 0):
            raise MapError("OccupancyGrid", "resolution", self.resolution, "a positive cell size in metres")
        occ = occ.astype(np.int8, copy=True)
        occ.setflags(write=False)
        object.__setattr__(self, "occupancy", occ)

    # -- shape ------------------------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """``(H, W)`` in cells."""
        return self.occupancy.shape  # type: ignore[return-value]

    @property
    def size_m(self) -> tuple[float, float]:
        """``(width, height)`` [m]."""
        h, w = self.shape
        return w * self.resolution, h * self.resolution

    def equals(self, other: OccupancyGrid) -> bool:
        """Same cells, resolution and origin (to 1e-9)."""
        return (self.shape == other.shape and bool(np.array_equal(self.occupancy, other.occupancy))
                and abs(self.resolution - other.resolution) < 1e-9
                and np.allclose(self.origin.as_array(), other.origin.as_array(), atol=1e-9))

    # -- frames -----------------------------------------------------------------------------------------
    def map_to_grid(self, points_map: np.ndarray) -> np.ndarray:
        """Map-frame points ``(N, 2)`` to continuous grid coordinates ``(N, 2)`` as ``(col, row)`` [cells]."""
        p = _points_2d(points_map)
        c, s = np.cos(self.origin.yaw), np.sin(self.origin.yaw)
        if p is None:  # let numpy say what is wrong with the shape
            p = np.atleast_2d(np.asarray(points_map, dtype=np.float64)) - [self.origin.x, self.origin.y]
            return np.stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]], axis=1) / self.resolution
        return map_to_grid_kernel(p, float(self.origin.x), float(self.origin.y), float(c), float(s),
                            float(self.resolution))

    def grid_to_map(self, cols_rows: np.ndarray) -> np.ndarray:
        """Continuous grid coordinates ``(N, 2)`` as ``(col, row)`` to map-frame points ``(N, 2)``."""
        p = _points_2d(cols_rows)
        c, s = np.cos(self.origin.yaw), np.sin(self.origin.yaw)
        if p is None:
            local = np.atleast_2d(np.asarray(cols_rows, dtype=np.float64)) * self.resolution
            return np.stack([c * local[:, 0] - s * local[:, 1] + self.origin.x,
                             s * local[:, 0] + c * local[:, 1] + self.origin.y], axis=1)
        return grid_to_map_kernel(p, float(self.origin.x), float(self.origin.y), float(c), float(s),
                            float(self.resolution))

    def cell_of(self, points_map: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, cols, inside)`` of the cells holding each point; ``inside`` is False off the grid."""
        p = _points_2d(points_map)
        h, w = self.shape
        if p is None:
            g = np.floor(self.map_to_grid(points_map)).astype(np.int64)
            inside = (g[:, 0] >= 0) & (g[:, 0] < w) & (g[:, 1] >= 0) & (g[:, 1] < h)
            return np.clip(g[:, 1], 0, h - 1), np.clip(g[:, 0], 0, w - 1), inside
        c, s = np.cos(self.origin.yaw), np.sin(self.origin.yaw)
        return _cell_of(p, float(self.origin.x), float(self.origin.y), float(c), float(s), float(self.resolution),
                        h, w)

    def cell_centers(self) -> np.ndarray:
        """Map-frame centres of all cells, ``(H, W, 2)``."""
        h, w = self.shape
        cols, rows = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        return self.grid_to_map(np.stack([cols.ravel(), rows.ravel()], axis=1)).reshape(h, w, 2)

    # -- derived fields ---------------------------------------------------------------------------------
    @property
    def free(self) -> np.ndarray:
        """Boolean ``(H, W)``: cells known to be free."""
        return self.occupancy == FREE

    @cached_property
    def distance_field(self) -> np.ndarray:
        """``(H, W)`` float64 [m]: distance from each cell centre to the nearest non-free cell centre.

        Unknown cells count as obstacles, as do cells beyond the grid's border.
        """
        padded = np.pad(self.free, 1, constant_values=False)
        return ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * self.resolution

    def clearance(self, points_map: np.ndarray) -> np.ndarray:
        """Lower bound [m] on the distance from each point ``(N, 2)`` to the nearest obstacle boundary.

        The field is sampled at the point's cell; subtracting one cell diagonal covers both the point's and the
        boundary's offsets from their cell centres, so the bound is conservative. Off-grid points get 0.
        """
        rows, cols, inside = self.cell_of(points_map)
        d = self.distance_field[rows, cols] - np.sqrt(2.0) * self.resolution
        return np.where(inside, np.maximum(d, 0.0), 0.0)

    # -- construction -----------------------------------------------------------------------------------
    @classmethod
    def from_segments(cls, segments: np.ndarray, resolution: float = 0.05,
                      bounds: tuple[float, float, float, float] | None = None,
                      unknown_outside: bool = False) -> OccupancyGrid:
        """Rasterise closed, oriented obstacle outlines ``(N, 4)`` (obstacle on the left of each segment).

        A cell is occupied when its centre lies inside an obstacle by the non-zero winding rule, so overlapping
        solids stay solid and holes (clockwise outlines) stay free. Geometry aligned to the cell boundaries is
        reproduced exactly, which makes ``trace -> rasterise`` round trips lossless.

        Args:
            segments: obstacle outlines, rows ``[x0, y0, x1, y1]`` [m].
            resolution: [m / cell].
            bounds: ``(xmin, ymin, xmax, ymax)`` [m] of the grid; defaults to the segments' bounding box.
            unknown_outside: mark cells outside every solid *and* outside the outermost wall as unknown.
        """
        segments = np.asarray(segments, dtype=np.float64).reshape(-1, 4)
        if bounds is None:
            if len(segments) == 0:
                raise MapError("OccupancyGrid.from_segments", "segments", 0, "at least one segment or bounds")
            bounds = (segments[:, [0, 2]].min(), segments[:, [1, 3]].min(),
                      segments[:, [0, 2]].max(), segments[:, [1, 3]].max())
        xmin, ymin, xmax, ymax = bounds
        w = max(1, int(np.ceil((xmax - xmin) / resolution - 1e-9)))
        h = max(1, int(np.ceil((ymax - ymin) / resolution - 1e-9)))
        winding = winding_numbers(segments, xmin + (np.arange(w) + 0.5) * resolution,
                                  ymin + (np.arange(h) + 0.5) * resolution)
        occ = np.where(winding != 0, OCCUPIED, FREE).astype(np.int8)
        if unknown_outside:
            outside = ndimage.label(occ == FREE)[0]
            border = np.unique(np.concatenate([outside[0], outside[-1], outside[:, 0], outside[:, -1]]))
            occ[np.isin(outside, border[border > 0])] = UNKNOWN
        return cls(occ, resolution, Pose2D(xmin, ymin, 0.0))


def winding_numbers(segments: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Winding number of oriented outlines ``(N, 4)`` around every grid point, shape ``(len(ys), len(xs))``.

    Counter-clockwise loops count +1, clockwise loops -1. Computed one row at a time from the crossings of
    that row's horizontal line, so the cost is ``O(H * N + H * W)``.
    """
    out = np.zeros((len(ys), len(xs)), dtype=np.int32)
    if len(segments) == 0:
        return out
    x0, y0, x1, y1 = segments.T
    for r, y in enumerate(ys):
        up = (y0 <= y) & (y1 > y)
        down = (y1 <= y) & (y0 > y)
        crossing = up | down
        if not crossing.any():
            continue
        sx0, sy0, sx1, sy1 = x0[crossing], y0[crossing], x1[crossing], y1[crossing]
        x_cross = sx0 + (y - sy0) * (sx1 - sx0) / (sy1 - sy0)
        direction = np.where(up[crossing], 1, -1)
        # A point at x is wound by each upward crossing to its right (+1) and downward crossing (-1).
        order = np.argsort(x_cross)
        x_sorted, d_sorted = x_cross[order], direction[order]
        right_sum = np.concatenate([np.cumsum(d_sorted[::-1])[::-1], [0]])
        out[r] = right_sum[np.searchsorted(x_sorted, xs, side="right")]
    return out
