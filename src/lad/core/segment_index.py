"""A uniform grid over wall segments: which segments lie near a point, for the lidar and collision checks.

The plane is cut into square cells of ``cell`` [m] from ``(x0, y0)``, ``nx`` columns by ``ny`` rows covering the
segments' bounding box. Every segment is listed in each cell its bounding box overlaps (compressed rows:
cell ``k`` holds ``items[starts[k]:starts[k + 1]]``), so a query visits only the cells around it and the cost
follows what is near, not the size of the map. A query near or beyond the border is clipped to the grid: no
segment lies outside it.

The index only ever *selects* segments; the callers test the selected ones with their own exact arithmetic,
so a result computed through the index equals the brute-force result over every segment (the selection is a
superset of the segments that can matter, and the tests are min / any over a set).

Example:
    >>> walls = np.array([[0.0, 0.0, 10.0, 0.0], [10.0, 0.0, 10.0, 10.0]])
    >>> index = build_segment_index(walls, cell=1.0)  # (a course this small gets one cell by default)
    >>> ids = np.empty(8, dtype=np.int64)
    >>> sorted(ids[:segments_near(index, 9.5, 5.0, 1.0, ids)].tolist())
    [1]
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

CELL = 2.0  # [m] side of a cell of a large course's index (docs/benchmarks.md: 1, 2 and 4 m side by side)
ONE_CELL_BELOW = 1000  # a course of fewer segments gets one cell: every query sees every segment


class SegmentIndex(NamedTuple):
    """Segments ``(N, 4)`` and the grid of cells listing them: a record numba kernels take as one argument.

    Only arrays, so a kernel called from Python can take the five of them (``*index``) and rebuild the record
    inside (``SegmentIndex(*arrays)``): numba types a tuple argument in Python at every call, arrays quickly.
    """

    segments: np.ndarray  # (N, 4) float64 [x0, y0, x1, y1] [m], C-contiguous
    frame: np.ndarray  # (7,) float64 [x0, y0, cell, nx, ny, finite, most]: cell (0, 0)'s lower-left corner [m],
    #                    cell side [m], columns, rows, 1.0 when every coordinate is finite (else 0.0: checked once
    #                    here, so the kernels need not read every segment at each call), and the most entries
    #                    one cell lists
    starts: np.ndarray  # (nx * ny + 1,) int64: cell k = row * nx + col lists items[starts[k]:starts[k + 1]]
    items: np.ndarray  # (M,) int64 segment ids
    listed: np.ndarray  # (4, M) float64 rows [ax, ay, ex, ey] [m]: entry q's segment items[q] as its first point
    #                    a and its direction e = b - a, each cell's segments side by side in memory (a loop over
    #                    a cell reads them as contiguous rows, which the compiler vectorises)

    @property
    def cell(self) -> float:
        """[m] side of a cell."""
        return float(self.frame[2])

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns) of the grid."""
        return int(self.frame[4]), int(self.frame[3])


def build_segment_index(segments, cell: float | None = None) -> SegmentIndex:
    """The index of ``segments`` ``(N, 4)`` [m] with cells of ``cell`` [m] (the segments are not copied when
    they already are a C-contiguous float64 array).

    ``cell=None`` picks the size by one rule: ``CELL`` for a course of ``ONE_CELL_BELOW`` segments or more,
    else one cell holding every segment. On a small course, looking cells up costs more than testing every
    segment (the lidar took 25 % longer on the 124-segment test course with 2 m cells, side by side).
    """
    segments = np.ascontiguousarray(segments, dtype=np.float64).reshape(-1, 4)
    if cell is None:
        cell = CELL if len(segments) >= ONE_CELL_BELOW else _extent(segments)
    if not (math.isfinite(cell) and cell > 0):
        raise ValueError(f"cell = {cell!r}: expected a positive cell size in metres")
    finite = bool(np.isfinite(segments).all())
    if len(segments) == 0 or not finite:
        # No segment (or non-finite ones, which the callers refuse): one empty cell.
        return SegmentIndex(segments, np.array([0.0, 0.0, float(cell), 1.0, 1.0, float(finite), 0.0]),
                            np.zeros(2, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros((4, 0)))
    xs, ys = segments[:, [0, 2]], segments[:, [1, 3]]
    x0, y0 = float(xs.min()) - 0.5 * cell, float(ys.min()) - 0.5 * cell
    nx = int(math.floor((float(xs.max()) - x0) / cell)) + 2
    ny = int(math.floor((float(ys.max()) - y0) / cell)) + 2
    starts, items = _fill(segments, x0, y0, float(cell), nx, ny)
    chosen = segments[items]  # (M, 4)
    listed = np.ascontiguousarray(np.stack([chosen[:, 0], chosen[:, 1], chosen[:, 2] - chosen[:, 0],
                                            chosen[:, 3] - chosen[:, 1]]))  # (4, M) the kernels' own e = b - a
    frame = np.array([x0, y0, float(cell), float(nx), float(ny), 1.0, float(np.diff(starts).max())])
    return SegmentIndex(segments, frame, starts, items, listed)


def _extent(segments: np.ndarray) -> float:
    """[m] a cell side that holds every segment in one cell (at least 1 m)."""
    if len(segments) == 0 or not np.isfinite(segments).all():
        return 1.0
    # (x0 lies half a cell below the lowest coordinate: with 4x the extent every segment is in cell (0, 0))
    return max(1.0, 4.0 * float(np.ptp(segments[:, [0, 2]])), 4.0 * float(np.ptp(segments[:, [1, 3]])))


@nb.njit(cache=True)
def _cell_span(lo, hi, origin, cell, n):
    """Cells ``a..b`` (clipped to ``0..n-1``) an interval ``[lo, hi]`` [m] overlaps."""
    a = int(math.floor((lo - origin) / cell))
    b = int(math.floor((hi - origin) / cell))
    return max(a, 0), min(b, n - 1)


@nb.njit(cache=True)
def _fill(segments, x0, y0, cell, nx, ny):
    counts = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(segments.shape[0]):
        c0, c1 = _cell_span(min(segments[i, 0], segments[i, 2]), max(segments[i, 0], segments[i, 2]), x0, cell, nx)
        r0, r1 = _cell_span(min(segments[i, 1], segments[i, 3]), max(segments[i, 1], segments[i, 3]), y0, cell, ny)
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                counts[r * nx + c + 1] += 1
    starts = np.cumsum(counts)
    items = np.empty(starts[-1], dtype=np.int64)
    fill = starts[:-1].copy()
    for i in range(segments.shape[0]):
        c0, c1 = _cell_span(min(segments[i, 0], segments[i, 2]), max(segments[i, 0], segments[i, 2]), x0, cell, nx)
        r0, r1 = _cell_span(min(segments[i, 1], segments[i, 3]), max(segments[i, 1], segments[i, 3]), y0, cell, ny)
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                k = r * nx + c
                items[fill[k]] = i
                fill[k] += 1
    return starts, items


@nb.njit(cache=True, inline="always")
def grid_frame(index):
    """``(x0, y0, cell, nx, ny)`` of the index's grid: corner [m], cell side [m], columns, rows."""
    f = index.frame
    return f[0], f[1], f[2], int(f[3]), int(f[4])


@nb.njit(cache=True)
def count_near(index, x, y, reach) -> int:
    """How many entries :func:`segments_near` may write for this query (the size its ``out`` needs)."""
    x0, y0, cell, nx, ny = grid_frame(index)
    c0, c1 = _cell_span(x - reach, x + reach, x0, cell, nx)
    r0, r1 = _cell_span(y - reach, y + reach, y0, cell, ny)
    total = 0
    for r in range(r0, r1 + 1):
        total += index.starts[r * nx + c1 + 1] - index.starts[r * nx + c0] if c1 >= c0 else 0
    return total


@nb.njit(cache=True)
def segments_near(index, x, y, reach, out) -> int:
    """Write into ``out`` the segments whose bounding box is within ``reach`` [m] of ``(x, y)``; the count.

    The same test as :func:`lad.sim.collision.near_segments` (bounding-box distance ``<= reach``) on the
    segments of the cells the query's square overlaps; a segment listed in several of them may appear more
    than once (every caller takes a min or an any over the list). ``out`` needs :func:`count_near` entries.
    """
    segments = index.segments
    x0, y0, cell, nx, ny = grid_frame(index)
    c0, c1 = _cell_span(x - reach, x + reach, x0, cell, nx)
    r0, r1 = _cell_span(y - reach, y + reach, y0, cell, ny)
    reach2 = reach * reach
    count = 0
    for r in range(r0, r1 + 1):
        if c1 < c0:
            break
        for k in range(index.starts[r * nx + c0], index.starts[r * nx + c1 + 1]):
            n = index.items[k]
            sx0, sy0, sx1, sy1 = segments[n, 0], segments[n, 1], segments[n, 2], segments[n, 3]
            dx = max(min(sx0, sx1) - x, 0.0, x - max(sx0, sx1))
            dy = max(min(sy0, sy1) - y, 0.0, y - max(sy0, sy1))
            if dx * dx + dy * dy <= reach2:
                out[count] = n
                count += 1
    return count
