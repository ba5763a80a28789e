"""Numba kernels of the global planner: the cost-to-go wavefront, its descent and any-angle shortcutting.

The search graph has one node per cell and 8-connected edges. A cell is *traversable* when its cost is below
:data:`lad.control.costmap.INSCRIBED`; an edge joins two traversable cells (or the source cell, which may
lie in the inscribed zone, and a traversable neighbour), a diagonal edge only when both cells it passes
between are traversable too (no cutting of obstacle corners). An edge of length ``l`` [m] (one cell or
sqrt(2) cells) between cells of costs ``c_a`` and ``c_b`` costs::

    l * (1 + weight * (c_a + c_b) / (2 * 252))

which is the integral of ``1 + weight * cost / 252`` along the straight line between the two cell centres
(half of it lies in each cell). Cost-to-go values are therefore metres of travel weighted by the costs they
pass, "[m-equivalent]"; with ``weight = 0`` they are 8-connected geodesic distances.

All coordinates here are continuous grid coordinates ``(col, row)`` [cells]; cell ``(r, c)`` covers
``[c, c + 1) x [r, r + 1)``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from lad.control.costmap import INSCRIBED, MAX_NON_LETHAL

_D_ROW = np.array([0, 0, 1, -1, 1, 1, -1, -1], dtype=np.int64)
_D_COL = np.array([1, -1, 0, 0, 1, -1, 1, -1], dtype=np.int64)


@nb.njit(cache=True, inline="always")
def _sift_up(heap, where, key, i):
    node = heap[i]
    while i > 0:
        parent = (i - 1) >> 1
        if key[heap[parent]] <= key[node]:
            break
        heap[i] = heap[parent]
        where[heap[i]] = i
        i = parent
    heap[i] = node
    where[node] = i


@nb.njit(cache=True, inline="always")
def _sift_down(heap, where, key, i, size):
    node = heap[i]
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and key[heap[child + 1]] < key[heap[child]]:
            child += 1
        if key[heap[child]] >= key[node]:
            break
        heap[i] = heap[child]
        where[heap[i]] = i
        i = child
    heap[i] = node
    where[node] = i


@nb.njit(cache=True, inline="always")
def _passable(costs, source, h, w, r, c, dr, dc):
    """Whether the edge from cell ``(r, c)`` (traversable or the source) to ``(r + dr, c + dc)`` exists."""
    nr, nc = r + dr, c + dc
    if nr < 0 or nr >= h or nc < 0 or nc >= w:
        return False
    if costs[nr, nc] >= INSCRIBED and nr * w + nc != source:
        return False
    if dr != 0 and dc != 0:
        return costs[r, nc] < INSCRIBED and costs[nr, c] < INSCRIBED
    return True


@nb.njit(cache=True)
def cost_to_go(costs: np.ndarray, source_row: int, source_col: int, resolution: float,
               weight: float) -> np.ndarray:
    """Dijkstra from one source cell over the graph of the module docstring (binary heap, decrease-key).

    Args:
        costs: ``(H, W)`` uint8 costmap.
        source_row, source_col: the goal's cell; it may lie in the inscribed zone (cost 253), not on a lethal one.
        resolution: [m / cell].
        weight: how much a cost of 252 multiplies the length of a step (``1 + weight``).

    Returns:
        ``(H, W)`` float64 cost-to-go [m-equivalent] to the source, ``inf`` where unreachable.
    """
    h, w = costs.shape
    n = h * w
    dist = np.full(n, np.inf)
    heap = np.empty(n, dtype=np.int64)
    where = np.full(n, -1, dtype=np.int64)  # heap index, -1 never queued, -2 done
    source = source_row * w + source_col
    if costs[source_row, source_col] > INSCRIBED:
        return dist.reshape(h, w)
    scale = weight / (2.0 * MAX_NON_LETHAL)
    diagonal = math.sqrt(2.0) * resolution
    dist[source] = 0.0
    heap[0] = source
    where[source] = 0
    size = 1
    while size > 0:
        u = heap[0]
        where[u] = -2
        size -= 1
        if size > 0:
            heap[0] = heap[size]
            where[heap[0]] = 0
            _sift_down(heap, where, dist, 0, size)
        r, c = u // w, u % w
        cu = float(costs[r, c])
        for k in range(8):
            dr, dc = _D_ROW[k], _D_COL[k]
            if not _passable(costs, source, h, w, r, c, dr, dc):
                continue
            v = (r + dr) * w + c + dc
            if where[v] == -2:
                continue
            step = diagonal if k >= 4 else resolution
            candidate = dist[u] + step * (1.0 + scale * (cu + float(costs[r + dr, c + dc])))
            if candidate < dist[v]:
                dist[v] = candidate
                if where[v] == -1:
                    heap[size] = v
                    where[v] = size
                    size += 1
                _sift_up(heap, where, dist, where[v])
    return dist.reshape(h, w)


@nb.njit(cache=True)
def descend(field: np.ndarray, costs: np.ndarray, source_row: int, source_col: int, start_row: int,
            start_col: int, resolution: float, weight: float) -> np.ndarray:
    """Cells ``(K, 2)`` as ``(row, col)`` from a reachable start cell to the source along the shortest-path tree.

    Each step goes to the neighbour that minimises ``field[neighbour] + edge cost``, i.e. the predecessor the
    wavefront came from, so the cost strictly decreases and the walk ends at the source.
    """
    h, w = costs.shape
    source = source_row * w + source_col
    scale = weight / (2.0 * MAX_NON_LETHAL)
    diagonal = math.sqrt(2.0) * resolution
    out = np.empty((h * w, 2), dtype=np.int64)
    r, c = start_row, start_col
    count = 0
    while True:
        out[count, 0], out[count, 1] = r, c
        count += 1
        if r * w + c == source or count >= h * w:
            break
        here = field[r, c]
        best, best_k = here, -1
        cu = float(costs[r, c])
        for k in range(8):
            dr, dc = _D_ROW[k], _D_COL[k]
            nr, nc = r + dr, c + dc
            # Downhill first (the cheapest test, failed by most neighbours), then whether the edge exists.
            if nr < 0 or nr >= h or nc < 0 or nc >= w or not field[nr, nc] < here:
                continue
            if not _passable(costs, source, h, w, r, c, dr, dc):
                continue
            step = diagonal if k >= 4 else resolution
            value = field[nr, nc] + step * (1.0 + scale * (cu + float(costs[nr, nc])))
            if value <= best + 1e-9 * (1.0 + best):
                best, best_k = value, k
        if best_k < 0:  # not on the tree (an unreachable start): the caller checks for this
            break
        r, c = r + _D_ROW[best_k], c + _D_COL[best_k]
    return out[:count].copy()


@nb.njit(cache=True)
def line_cost(costs: np.ndarray, x0: float, y0: float, x1: float, y1: float, resolution: float,
              weight: float, exempt_a: int, exempt_b: int):
    """Integral of ``1 + weight * cost / 252`` [m-equivalent] along a straight line in grid coordinates.

    The line is traversed cell by cell (Amanatides & Woo); where it passes exactly through a cell corner, the
    two cells beside the corner are checked as well. Returns ``(cost, clear)``: ``clear`` is False when the
    line touches an untraversable cell other than the flat indices ``exempt_a`` and ``exempt_b`` (the cells
    the path starts and ends in, which may lie in the inscribed zone), or leaves the grid.
    """
    h, w = costs.shape
    dx, dy = x1 - x0, y1 - y0
    length = math.hypot(dx, dy) * resolution  # [m]
    col, row = int(math.floor(x0)), int(math.floor(y0))
    step_c = 1 if dx > 0 else -1
    step_r = 1 if dy > 0 else -1
    inf = np.inf
    t_max_c = ((col + (1 if dx > 0 else 0)) - x0) / dx if dx != 0.0 else inf
    t_max_r = ((row + (1 if dy > 0 else 0)) - y0) / dy if dy != 0.0 else inf
    t_delta_c = abs(1.0 / dx) if dx != 0.0 else inf
    t_delta_r = abs(1.0 / dy) if dy != 0.0 else inf
    total, clear, t = 0.0, True, 0.0
    scale = weight / MAX_NON_LETHAL
    while True:
        if row < 0 or row >= h or col < 0 or col >= w:
            return inf, False
        cost = costs[row, col]
        if cost >= INSCRIBED and row * w + col != exempt_a and row * w + col != exempt_b:
            clear = False
        t_next = min(t_max_c, t_max_r, 1.0)
        total += (t_next - t) * length * (1.0 + scale * min(float(cost), float(MAX_NON_LETHAL)))
        if t_next >= 1.0:
            break
        t = t_next
        if abs(t_max_c - t_max_r) <= 1e-12:  # through a corner: the two cells beside it must be clear
            for rr, cc in ((row + step_r, col), (row, col + step_c)):
                if rr < 0 or rr >= h or cc < 0 or cc >= w or costs[rr, cc] >= INSCRIBED:
                    if rr * w + cc != exempt_a and rr * w + cc != exempt_b:
                        clear = False
            col += step_c
            row += step_r
            t_max_c += t_delta_c
            t_max_r += t_delta_r
        elif t_max_c < t_max_r:
            col += step_c
            t_max_c += t_delta_c
        else:
            row += step_r
            t_max_r += t_delta_r
    return total, clear


@nb.njit(cache=True, inline="always")
def _move_cost(costs, x0, y0, x1, y1, resolution, weight, exempt_a, exempt_b):
    """:func:`line_cost` of one grid move between cell centres (:func:`_grid_step`), the same arithmetic without
    the traversal's set-up: the line spends half its length in each cell (``t`` is 0.5 exactly at the border
    or corner), and a diagonal checks the two cells beside the corner."""
    h, w = costs.shape
    length = math.hypot(x1 - x0, y1 - y0) * resolution  # [m]
    row, col = int(math.floor(y0)), int(math.floor(x0))
    row1, col1 = int(math.floor(y1)), int(math.floor(x1))
    if row < 0 or row >= h or col < 0 or col >= w:
        return np.inf, False
    scale = weight / MAX_NON_LETHAL
    cost = costs[row, col]
    clear = not (cost >= INSCRIBED and row * w + col != exempt_a and row * w + col != exempt_b)
    total = 0.5 * length * (1.0 + scale * min(float(cost), float(MAX_NON_LETHAL)))
    if row1 != row and col1 != col:  # through a corner
        for rr, cc in ((row1, col), (row, col1)):
            if rr < 0 or rr >= h or cc < 0 or cc >= w or costs[rr, cc] >= INSCRIBED:
                if rr * w + cc != exempt_a and rr * w + cc != exempt_b:
                    clear = False
    if row1 < 0 or row1 >= h or col1 < 0 or col1 >= w:
        return np.inf, False
    cost = costs[row1, col1]
    if cost >= INSCRIBED and row1 * w + col1 != exempt_a and row1 * w + col1 != exempt_b:
        clear = False
    total += 0.5 * length * (1.0 + scale * min(float(cost), float(MAX_NON_LETHAL)))
    return total, clear


@nb.njit(cache=True, inline="always")
def _grid_step(points, i):
    """Whether ``points[i]`` and ``points[i + 1]`` are cell centres one of the 8 grid moves apart."""
    x0, y0, x1, y1 = points[i, 0], points[i, 1], points[i + 1, 0], points[i + 1, 1]
    if (x0 - math.floor(x0) != 0.5 or y0 - math.floor(y0) != 0.5 or x1 - math.floor(x1) != 0.5
            or y1 - math.floor(y1) != 0.5):
        return False
    dx, dy = abs(x1 - x0), abs(y1 - y0)
    return (dx == 1.0 or dx == 0.0) and (dy == 1.0 or dy == 0.0) and dx + dy > 0.0


@nb.njit(cache=True)
def shortcut(points: np.ndarray, costs: np.ndarray, resolution: float, weight: float, exempt_a: int,
             exempt_b: int, tolerance: float, patience: int) -> np.ndarray:
    """Any-angle shortcutting of a polyline ``(K, 2)`` in grid coordinates; returns the kept vertices ``(J, 2)``.

    A straight line from vertex ``i`` to a later vertex ``j`` replaces the vertices between them when it
    stays on traversable cells and costs at most ``(1 + tolerance)`` times the stretch of polyline it
    replaces (both measured with :func:`line_cost`), so shortcuts remove the grid's staircase without trading
    clearance for length any more than the wavefront did. From each kept vertex the farthest acceptable
    vertex is taken, looking ``patience`` vertices beyond the last acceptable one.

    A line along a straight run of the polyline (cell centres one and the same grid move apart, every step
    clear) is accepted without tracing it: it crosses exactly the cells, corners and fractions of cells of
    the steps it replaces, so its cost equals theirs up to rounding, which :func:`_run_rounding` bounds far
    below the comparison's 1e-9 slack; traced, it would be accepted all the same (half the traced cells of a
    typical plan).
    """
    k = points.shape[0]
    to_go = np.zeros(k)  # cost along the polyline from each vertex to the end
    run_end = np.arange(k)  # the last vertex of the straight run of clear grid moves starting at each vertex
    steps = np.zeros(k)  # the sum of the (capped) cost steps between the cells of consecutive grid moves to the end
    for i in range(k - 2, -1, -1):
        move = _grid_step(points, i)
        x0, y0, x1, y1 = points[i, 0], points[i, 1], points[i + 1, 0], points[i + 1, 1]
        if move:
            cost, clear = _move_cost(costs, x0, y0, x1, y1, resolution, weight, exempt_a, exempt_b)
        else:
            cost, clear = line_cost(costs, x0, y0, x1, y1, resolution, weight, exempt_a, exempt_b)
        to_go[i] = to_go[i + 1] + cost
        steps[i] = steps[i + 1]
        if clear and move:  # (clear: both cells lie on the grid)
            here = min(costs[int(math.floor(points[i, 1])), int(math.floor(points[i, 0]))], MAX_NON_LETHAL)
            there = min(costs[int(math.floor(points[i + 1, 1])), int(math.floor(points[i + 1, 0]))], MAX_NON_LETHAL)
            steps[i] += abs(float(here) - float(there))
            run_end[i] = i + 1
            if (run_end[i + 1] > i + 1 and points[i + 2, 0] - points[i + 1, 0] == points[i + 1, 0] - points[i, 0]
                    and points[i + 2, 1] - points[i + 1, 1] == points[i + 1, 1] - points[i, 1]):
                run_end[i] = run_end[i + 1]
    # The bound assumes cell costs that only lengthen a line, and a budget no smaller than the stretch it replaces.
    runs_proven = weight >= 0.0 and tolerance >= 0.0
    kept = np.empty(k, dtype=np.int64)
    kept[0] = 0
    n_kept = 1
    i = 0
    while i < k - 1:
        best = i + 1
        j = i + 2
        misses = 0
        while j < k and misses <= patience:
            if (j <= run_end[i] and runs_proven
                    and _run_rounding(j - i, resolution, weight, to_go[i], steps[i] - steps[j]) < 1e-9):
                accept = True  # a straight run: see the docstring
            else:
                cost, clear = line_cost(costs, points[i, 0], points[i, 1], points[j, 0], points[j, 1], resolution,
                                        weight, exempt_a, exempt_b)
                accept = clear and cost <= (to_go[i] - to_go[j]) * (1.0 + tolerance) + 1e-9
            if accept:
                best = j
                misses = 0
            else:
                misses += 1
            j += 1
        kept[n_kept] = best
        n_kept += 1
        i = best
    return points[kept[:n_kept]].copy()


@nb.njit(cache=True, inline="always")
def _run_rounding(m, resolution, weight, to_go, variation):
    """A bound [m-equivalent] on how far rounding can set :func:`line_cost` of a straight line of ``m`` grid moves
    apart from the ``to_go`` difference of its steps (the same sum in exact arithmetic).

    With ``u`` the unit roundoff: the line's cell fractions come from ``t`` accumulated over ``m`` steps, each
    off by at most ``(m + 2) u``, and such errors shift length between neighbouring cells, so they cost at most
    ``(m + 2) u length`` times the total variation of ``1 + weight * cost / 252`` along the cells
    (``variation``: the sum of the cost steps, capped at 252); products and the sum round by at most
    ``(m + 10) u length (1 + weight)``; the steps' ``to_go`` difference by at most ``(m + 10) u to_go``.
    Bounded here with a factor 4 to spare.
    """
    u = 1.1102230246251565e-16  # 2 ** -53
    length = (m + 1.0) * 1.5 * resolution  # > m sqrt(2) resolution, the longest such line [m]
    scale = weight / MAX_NON_LETHAL
    return 4.0 * u * ((m + 10.0) * length * (1.0 + weight) + (m + 2.0) * length * scale * variation
                      + (m + 10.0) * to_go)
