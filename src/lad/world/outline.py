"""Tracing occupancy grids into exact obstacle outlines, and checking that outlines close.

A map made by real SLAM arrives as an occupancy grid; lidar and footprint collision want line segments. The
outline of a grid's obstacles is the set of cell edges between an obstacle cell and a free one, oriented so
the obstacle lies on the *left* (counter-clockwise around solids, clockwise around holes) and merged into
maximal straight runs. Rasterising the outlines again with :meth:`OccupancyGrid.from_segments` gives back
the same obstacle cells, so real maps and generated courses share one geometry.

Corners where two obstacle cells touch only diagonally are visited by two boundary passes. Each closed walk is
split at such repeated corners, so every loop this module returns is simple (no vertex twice).
"""

from __future__ import annotations

import numba as nb
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from lad.core.errors import CourseError
from lad.core.intersect import segments_touch
from lad.core.segment_index import build_segment_index, segments_near
from lad.world.grid import OCCUPIED, UNKNOWN, OccupancyGrid

# Directions of cell-edge steps, in counter-clockwise order: a left turn is (d + 1) % 4.
_STEP_COL = np.array([1, 0, -1, 0], dtype=np.int64)  # E, N, W, S
_STEP_ROW = np.array([0, 1, 0, -1], dtype=np.int64)


def trace_outlines(grid: OccupancyGrid, *, unknown_is_obstacle: bool = True) -> np.ndarray:
    """The exact boundary of a grid's obstacle cells as merged, oriented, closed outlines.

    Obstacle cells are the occupied ones (plus the unknown ones when ``unknown_is_obstacle``); everything
    beyond the grid's border counts as free, so an obstacle cell on the border gets an outline along the
    border and every loop closes. Segments come loop by loop, each loop in travel order (the end of a segment
    is the start of the next; the last one ends where the loop's first one starts), and each straight run of
    cell edges is one segment. The output is a pure function of the grid: same grid, same array, same order.

    Args:
        grid: the occupancy grid; its ``origin`` (including yaw) places the outlines in the map frame.
        unknown_is_obstacle: count unknown cells (-1) as obstacles; otherwise they count as free.

    Returns:
        Segments ``(N, 4)`` float64, rows ``[x0, y0, x1, y1]`` [m] in the map frame, obstacle on the left.
        An obstacle-free grid gives ``(0, 4)``.

    Example:
        >>> g = OccupancyGrid(np.array([[100]]), 1.0)
        >>> trace_outlines(g)  # one counter-clockwise square
        array([[0., 0., 1., 0.],
               [1., 0., 1., 1.],
               [1., 1., 0., 1.],
               [0., 1., 0., 0.]])
    """
    occ = grid.occupancy
    mask = occ == OCCUPIED
    if unknown_is_obstacle:
        mask |= occ == UNKNOWN
    cells = _trace_mask(np.ascontiguousarray(mask), _STEP_COL, _STEP_ROW)  # (N, 4) [col, row, col, row]
    if len(cells) == 0:
        return np.zeros((0, 4), dtype=np.float64)
    start = grid.grid_to_map(cells[:, 0:2].astype(np.float64))
    end = grid.grid_to_map(cells[:, 2:4].astype(np.float64))
    return np.ascontiguousarray(np.hstack([start, end]))


@nb.njit(cache=True)
def _trace_mask(mask: np.ndarray, step_col: np.ndarray, step_row: np.ndarray) -> np.ndarray:
    """Outline segments of ``mask (H, W)`` in vertex coordinates, rows ``[col0, row0, col1, row1]`` (int64).

    Vertex ``(col, row)`` is the lower-left corner of cell ``(row, col)``. Directed edge ``(vertex, d)``
    leaves the vertex in direction ``d`` (E, N, W, S) and exists when the cell on its left is an obstacle and
    the cell on its right is not.
    """
    h, w = mask.shape
    vw = w + 1
    nv = (h + 1) * vw
    exists = np.zeros((nv, 4), dtype=np.bool_)
    n_edges = 0
    for r in range(h + 1):
        for c in range(w + 1):
            ll = r > 0 and c > 0 and mask[r - 1, c - 1]
            lr = r > 0 and c < w and mask[r - 1, c]
            ul = r < h and c > 0 and mask[r, c - 1]
            ur = r < h and c < w and mask[r, c]
            v = r * vw + c
            exists[v, 0] = ur and not lr
            exists[v, 1] = ul and not ur
            exists[v, 2] = ll and not ul
            exists[v, 3] = lr and not ll
            n_edges += exists[v, 0] + exists[v, 1] + exists[v, 2] + exists[v, 3]

    out = np.empty((n_edges, 4), dtype=np.int64)
    n_out = 0
    visited = np.zeros((nv, 4), dtype=np.bool_)
    walk = np.empty(n_edges + 1, dtype=np.int64)  # vertices of the closed walk being traced
    stack = np.empty(n_edges + 1, dtype=np.int64)  # loop-erasure stack of vertices
    position = np.full(nv, -1, dtype=np.int64)  # index of each vertex in ``stack``, or -1
    for v0 in range(nv):
        for d0 in range(4):
            if not exists[v0, d0] or visited[v0, d0]:
                continue
            # Follow the boundary, turning left where there is a choice (diagonal corners).
            n = 0
            v, d = v0, d0
            while True:
                visited[v, d] = True
                walk[n] = v
                n += 1
                v = v + step_row[d] * vw + step_col[d]
                for turn in (1, 0, 3):
                    e = (d + turn) % 4
                    if exists[v, e]:
                        d = e
                        break
                if v == v0 and d == d0:
                    break
            walk[n] = v0
            # Split the closed walk into simple loops wherever it revisits a vertex (loop erasure).
            top = 0
            for k in range(n + 1):
                u = walk[k]
                i = position[u]
                if i < 0:
                    position[u] = top
                    stack[top] = u
                    top += 1
                    continue
                n_out = _emit_loop(stack, i, top, vw, out, n_out)
                for j in range(i + 1, top):
                    position[stack[j]] = -1
                top = i + 1
            position[walk[0]] = -1
    return out[:n_out]


@nb.njit(cache=True)
def _emit_loop(stack: np.ndarray, first: int, top: int, vw: int, out: np.ndarray, n_out: int) -> int:
    """Write the simple loop ``stack[first:top]`` (closed back to ``stack[first]``) as merged segments."""
    m = top - first
    # A vertex is a corner when the edge into it and the edge out of it differ in direction.
    k0 = -1
    for k in range(m):
        prev = stack[first + (k - 1) % m]
        cur = stack[first + k]
        nxt = stack[first + (k + 1) % m]
        if (cur - prev) != (nxt - cur):
            k0 = k
            break
    start = stack[first + k0]
    for j in range(1, m + 1):
        k = (k0 + j) % m
        prev = stack[first + (k - 1) % m]
        cur = stack[first + k]
        nxt = stack[first + (k + 1) % m]
        if (cur - prev) != (nxt - cur):
            out[n_out, 0] = start % vw
            out[n_out, 1] = start // vw
            out[n_out, 2] = cur % vw
            out[n_out, 3] = cur // vw
            n_out += 1
            start = cur
    return n_out


def simplify_outlines(segments: np.ndarray, tolerance: float) -> np.ndarray:
    """Fewer segments for traced outlines, moving them at most ``tolerance`` [m] and only into free space.

    Each loop of :func:`trace_outlines`' output (segments in travel order, obstacle on the left) keeps its
    first vertex and is walked greedily: a chord from the current vertex replaces the run of segments up to
    the farthest vertex such that every vertex it skips lies within ``tolerance`` of it and on its left (the
    obstacle's side) or on it. The chord then runs through free space or along the old outline, so each
    obstacle only grows: a ray or a footprint that met an obstacle before still meets one (nothing opens a gap
    through a wall). A loop whose chords would cross one another (possible across gaps narrower than twice
    the tolerance) keeps its traced segments. ``tolerance = 0`` merges only collinear runs: the tracer's
    output itself.

    Args:
        segments: ``(N, 4)`` [m] loops as :func:`trace_outlines` returns them.
        tolerance: [m] how far a skipped vertex may lie from its chord, >= 0 (at most a cell is sensible).

    Returns:
        ``(N', 4)`` float64, ``N' <= N``, loop by loop in travel order, obstacle on the left.
    """
    segments = np.ascontiguousarray(segments, dtype=np.float64).reshape(-1, 4)
    if not (np.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance = {tolerance!r}: expected a distance >= 0 in metres")
    if len(segments) == 0 or tolerance == 0:
        return segments.copy()
    starts = np.flatnonzero(np.r_[True, np.any(segments[1:, 0:2] != segments[:-1, 2:4], axis=1)])
    loop_starts = np.r_[starts, len(segments)].astype(np.int64)
    out, loop_of, n = _simplify_loops(segments, loop_starts, float(tolerance))
    out, loop_of = out[:n], loop_of[:n]
    bad = _self_crossing_loops(build_segment_index(out), loop_of, len(loop_starts) - 1)
    if not bad.any():
        return out
    keep = ~bad[loop_of]
    parts, order = [], []
    for k in np.flatnonzero(bad):  # those loops as traced
        parts.append(segments[loop_starts[k]:loop_starts[k + 1]])
        order.append(k)
    merged = np.vstack([out[keep]] + parts)
    rank = np.concatenate([loop_of[keep], np.repeat(order, [len(p) for p in parts]).astype(np.int64)])
    return np.ascontiguousarray(merged[np.argsort(rank, kind="stable")])


@nb.njit(cache=True)
def _simplify_loops(segments, loop_starts, tolerance):
    """The greedy chords of every loop (see :func:`simplify_outlines`): ``(segments, loop of each, count)``."""
    out = np.empty_like(segments)
    loop_of = np.empty(segments.shape[0], dtype=np.int64)
    n = 0
    for k in range(loop_starts.shape[0] - 1):
        a, b = loop_starts[k], loop_starts[k + 1]
        m = b - a  # vertices of the loop: the segments' starts; vertex m is vertex 0 again
        i = 0
        while i < m:
            xi, yi = segments[a + i, 0], segments[a + i, 1]
            best = i + 1
            j = i + 2
            while j <= m:
                xj, yj = (segments[a + j, 0], segments[a + j, 1]) if j < m else (segments[a, 0], segments[a, 1])
                ex, ey = xj - xi, yj - yi
                length = np.sqrt(ex * ex + ey * ey)
                if length == 0.0:
                    break
                ok = True
                for q in range(i + 1, j):
                    px, py = segments[a + q, 0] - xi, segments[a + q, 1] - yi
                    side = ex * py - ey * px  # > 0: the vertex is left of the chord
                    if side < -1e-12 * length or side > tolerance * length:
                        ok = False
                        break
                if not ok:
                    break
                best = j
                j += 1
            xj, yj = (segments[a + best, 0], segments[a + best, 1]) if best < m else (segments[a, 0], segments[a, 1])
            out[n, 0], out[n, 1], out[n, 2], out[n, 3] = xi, yi, xj, yj
            loop_of[n] = k
            n += 1
            i = best
    return out, loop_of, n


@nb.njit(cache=True)
def _self_crossing_loops(index, loop_of, n_loops):
    """Loops whose segments touch anywhere but where consecutive ones meet (or that double back)."""
    segments = index.segments
    bad = np.zeros(n_loops, dtype=np.bool_)
    n = segments.shape[0]
    near = np.empty(index.items.shape[0], dtype=np.int64)  # (room for every entry of every cell)
    for i in range(n):
        k = loop_of[i]
        if bad[k]:
            continue
        ax, ay, bx, by = segments[i, 0], segments[i, 1], segments[i, 2], segments[i, 3]
        cx, cy = 0.5 * (ax + bx), 0.5 * (ay + by)
        reach = 0.5 * np.sqrt((bx - ax) ** 2 + (by - ay) ** 2) + 1e-9
        count = segments_near(index, cx, cy, reach, near)
        for q in range(count):
            j = near[q]
            if j <= i or loop_of[j] != k:
                continue
            dx, dy, ex, ey = segments[j, 0], segments[j, 1], segments[j, 2], segments[j, 3]
            follows = (bx == dx and by == dy) or (ex == ax and ey == ay)
            if follows:
                # Consecutive: they meet at one end; doubling back along the same line is a crossing.
                ux, uy, vx, vy = bx - ax, by - ay, ex - dx, ey - dy
                if ux * vy - uy * vx == 0.0 and ux * vx + uy * vy < 0.0:
                    bad[k] = True
                continue
            if segments_touch(ax, ay, bx, by, dx, dy, ex, ey):
                bad[k] = True
                break
    return bad


def _as_segments(segments, source) -> np.ndarray:
    """Validate ``segments`` as a finite ``(N, 4)`` float64 array; CourseError otherwise."""
    try:
        arr = np.asarray(segments, dtype=np.float64)
    except (TypeError, ValueError):
        raise CourseError(source, "segments", segments,
                          "an (N, 4) array of [x0, y0, x1, y1] in metres") from None
    if arr.size == 0:
        return np.zeros((0, 4), dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise CourseError(source, "segments", arr.shape, "an (N, 4) array of [x0, y0, x1, y1] in metres",
                          "wrong shape")
    bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
    if len(bad):
        i = int(bad[0])
        raise CourseError(source, f"segments[{i}]", arr[i].tolist(), "finite coordinates in metres")
    return arr


def _point_ids(arr: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Point ids of the starts ``(N,)`` and ends ``(N,)``: endpoints closer than ``tol`` share an id."""
    points = np.vstack([arr[:, 0:2], arr[:, 2:4]])  # (2N, 2)
    pairs = cKDTree(points).query_pairs(r=tol, p=np.inf, output_type="ndarray")  # (K, 2)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points)))
    _, ids = connected_components(graph, directed=False)
    n = len(arr)
    return ids[:n], ids[n:]


def check_closed(segments, source, *, tol: float = 1e-6) -> None:
    """Raise :class:`CourseError` unless the segments form closed loops.

    Closed means that at every point, as many segments start as end there (to within ``tol`` [m]): following
    each segment's end to the start of another always comes back. The error names the first segment (in input
    order) with an open end and quotes the open point's coordinates.

    Args:
        segments: outlines ``(N, 4)``, rows ``[x0, y0, x1, y1]`` [m]; orientation is not checked.
        source: the file or component the segments came from (quoted in the error).
        tol: [m] distance under which two endpoints are the same point.

    Raises:
        CourseError: the array is malformed, not finite, or some outline is open.
    """
    arr = _as_segments(segments, source)
    if len(arr) == 0:
        return
    start_ids, end_ids = _point_ids(arr, tol)
    n_points = int(max(start_ids.max(), end_ids.max())) + 1
    balance = (np.bincount(start_ids, minlength=n_points)
               - np.bincount(end_ids, minlength=n_points))  # (P,) starts minus ends at each point
    open_end = balance[end_ids] < 0
    open_start = balance[start_ids] > 0
    bad = np.flatnonzero(open_end | open_start)
    if len(bad) == 0:
        return
    i = int(bad[0])
    x0, y0, x1, y1 = (float(v) for v in arr[i])
    if open_end[i]:
        problem = f"the outline is open at its end ({x1:.9g}, {y1:.9g}): no segment starts there"
    else:
        problem = f"the outline is open at its start ({x0:.9g}, {y0:.9g}): no segment ends there"
    raise CourseError(source, f"segments[{i}]", [x0, y0, x1, y1],
                      "closed outlines: every segment ends where another one starts", problem)


def outline_loops(segments, *, source="outline_loops", tol: float = 1e-6) -> list[np.ndarray]:
    """Group closed outlines into loops, each ``(M, 4)`` in travel order (segment k ends where k + 1 starts).

    Loops are found by following each segment's end to an unused segment starting there, preferring the next
    segment of the input (so the loops of :func:`trace_outlines` come back as traced), and otherwise the
    lowest-numbered one. Loops are listed in the order of their first segment in the input.

    Args:
        segments: closed outlines ``(N, 4)`` [m].
        source: quoted in the error when the outlines are not closed.
        tol: [m] distance under which two endpoints are the same point.

    Raises:
        CourseError: the outlines are not closed (see :func:`check_closed`).
    """
    arr = _as_segments(segments, source)
    check_closed(arr, source, tol=tol)
    if len(arr) == 0:
        return []
    start_ids, end_ids = _point_ids(arr, tol)
    starting_at: dict[int, list[int]] = {}
    for i, p in enumerate(start_ids.tolist()):
        starting_at.setdefault(p, []).append(i)
    for lst in starting_at.values():
        lst.reverse()  # pop() from the end yields the lowest index first
    used = np.zeros(len(arr), dtype=bool)
    loops = []
    for first in range(len(arr)):
        if used[first]:
            continue
        loop = [first]
        used[first] = True
        home = int(start_ids[first])
        i = first
        while int(end_ids[i]) != home:
            p = int(end_ids[i])
            if i + 1 < len(arr) and not used[i + 1] and int(start_ids[i + 1]) == p:
                nxt = i + 1
            else:
                candidates = starting_at[p]
                while used[candidates[-1]]:
                    candidates.pop()
                nxt = candidates[-1]
            used[nxt] = True
            loop.append(nxt)
            i = nxt
        loops.append(arr[loop])
    return loops

