"""Planner kernels: the shortcut's straight-run fast path keeps every decision of the plain line-by-line search."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lad.control.costmap import LETHAL
from lad.control.planner import Planner
from lad.control.wavefront import _move_cost, _run_rounding, descend, line_cost, shortcut
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course

ARTA = get_spec("arta").footprint


def reference_shortcut(points, costs, resolution, weight, exempt_a, exempt_b, tolerance, patience):
    """:func:`shortcut` as it was before the straight-run fast path: every candidate line traced."""
    k = len(points)
    to_go = np.zeros(k)
    for i in range(k - 2, -1, -1):
        to_go[i] = to_go[i + 1] + line_cost(costs, *points[i], *points[i + 1], resolution, weight, exempt_a,
                                            exempt_b)[0]
    kept, i = [0], 0
    while i < k - 1:
        best, j, misses = i + 1, i + 2, 0
        while j < k and misses <= patience:
            cost, clear = line_cost(costs, *points[i], *points[j], resolution, weight, exempt_a, exempt_b)
            with np.errstate(invalid="ignore"):  # inf - inf: a line off the grid
                accept = clear and cost <= (to_go[i] - to_go[j]) * (1.0 + tolerance) + 1e-9
            if accept:
                best, misses = j, 0
            else:
                misses += 1
            j += 1
        kept.append(best)
        i = best
    return points[kept]


def polyline(field, costs, goal_cell, start_cell, start_xy, goal_xy, resolution, weight):
    """The planner's raw polyline (grid coordinates): start point, the descent's cell centres, goal point."""
    cells = descend(field, costs, goal_cell[0], goal_cell[1], start_cell[0], start_cell[1], resolution, weight)
    return np.vstack([start_xy, cells[:, ::-1] + 0.5, goal_xy])


def test_shortcut_equals_the_plain_search_on_course_plans():
    for name in ("test", "train-apartment", "validation"):
        course = get_course(name)
        planner = Planner(course.grid, ARTA)
        costs, w = planner._costs, planner._costs.shape[1]
        res, weight = float(course.grid.resolution), planner.config.cost_weight
        goals = course.goal_array()
        rng = np.random.default_rng(3)
        for start, goal in zip(goals[:-1], goals[1:], strict=True):
            field = planner.goal_field(goal)
            g = course.grid.map_to_grid(np.array([start[:2], goal[:2]]))
            cell = (int(g[0, 1]), int(g[0, 0]))
            if costs[cell] >= 253 or not math.isfinite(field.values[cell]):
                continue
            raw = polyline(field.values, costs, field.goal_cell, cell, g[0], g[1], res, weight)
            own, goal_flat = cell[0] * w + cell[1], field.goal_cell[0] * w + field.goal_cell[1]
            for tolerance, patience in ((0.0, 10), (0.05, 3), (0.0, 0), (-1e-12, 10)):  # (< 0: no runs taken)
                expected = reference_shortcut(raw, costs, res, weight, own, goal_flat, tolerance, patience)
                got = shortcut(raw, costs, res, weight, own, goal_flat, tolerance, patience)
                np.testing.assert_array_equal(got, expected)
            # Weights and resolutions the course does not use, on the same polyline.
            for _ in range(3):
                r, wt = float(rng.uniform(0.01, 0.2)), float(rng.choice([0.0, 0.5, 5.0, 40.0]))
                np.testing.assert_array_equal(shortcut(raw, costs, r, wt, own, goal_flat, 0.0, 10),
                                              reference_shortcut(raw, costs, r, wt, own, goal_flat, 0.0, 10))


def straight_runs(rng, costs):
    """A polyline of long straight runs of grid moves (some through obstacles, some off centre, some off the grid)."""
    h, w = costs.shape
    moves = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]
    point = np.array([w / 2 + 0.5, h / 2 + 0.5])
    points = [point.copy()]
    for _ in range(int(rng.integers(3, 8))):
        move = np.array(moves[int(rng.integers(8))], dtype=float)
        for _ in range(int(rng.integers(1, 320))):
            point = point + move
            points.append(point.copy())
        if rng.random() < 0.2:  # a point off the cell centres
            point = point + rng.uniform(-0.4, 0.4, 2)
            points.append(point.copy())
    return np.array(points)


@pytest.mark.parametrize("seed", range(12))
def test_shortcut_equals_the_plain_search_on_long_straight_runs(seed):
    rng = np.random.default_rng(seed)
    h, w = 700, 700
    # Smoothly varying costs with a few sharp steps and obstacles: long runs cross many cost changes.
    rows, cols = np.mgrid[0:h, 0:w]
    smooth = 126 + 126 * np.sin(rows / rng.uniform(5, 60) + rng.uniform(0, 6)) * np.cos(cols / rng.uniform(5, 60))
    costs = np.clip(smooth + rng.integers(-20, 20, (h, w)) * (rng.random((h, w)) < 0.3), 0, 252).astype(np.uint8)
    costs[rng.integers(0, h, 40), rng.integers(0, w, 40)] = LETHAL
    points = straight_runs(rng, costs)
    on_grid = points[(points.min(axis=1) >= 0) & (points[:, 0] < w) & (points[:, 1] < h)].astype(int)
    blocked = on_grid[rng.integers(1, len(on_grid), 4)]
    costs[blocked[:, 1], blocked[:, 0]] = LETHAL  # obstacles on the runs themselves
    exempt = int(math.floor(points[0, 1])) * w + int(math.floor(points[0, 0]))
    for weight in (0.0, 5.0, 60.0, -0.5):  # (a negative weight, which the planner refuses: no runs taken)
        for resolution in (0.05, 0.5):
            expected = reference_shortcut(points, costs, resolution, weight, exempt, -1, 0.0, 10)
            np.testing.assert_array_equal(shortcut(points, costs, resolution, weight, exempt, -1, 0.0, 10), expected)


@pytest.mark.parametrize("seed", range(6))
def test_run_rounding_bounds_the_gap_between_a_straight_line_and_its_steps(seed):
    rng = np.random.default_rng(100 + seed)
    h, w = 400, 400
    costs = rng.integers(0, 253, (h, w)).astype(np.uint8)  # the worst case: costs jump at every cell
    costs[:, :3] = rng.integers(0, 2, (h, 3)) * 252
    worst = 0.0
    moves = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]
    for _ in range(40):
        m = int(rng.integers(2, 390))
        move = np.array(moves[int(rng.integers(8))], dtype=float)
        # A start cell from which m moves stay on the grid (the run's middle is the grid's middle or beyond).
        start = np.array([w / 2, h / 2]) - move * (m / 2) + rng.integers(-4, 5, 2) * (move == 0) + 0.5
        start = np.floor(start) + 0.5
        points = start + np.arange(m + 1)[:, None] * move
        weight, resolution = float(rng.choice([1.0, 5.0, 60.0])), float(rng.choice([0.02, 0.05, 0.3]))
        to_go = np.zeros(m + 1)
        for i in range(m - 1, -1, -1):
            to_go[i] = to_go[i + 1] + line_cost(costs, *points[i], *points[i + 1], resolution, weight, -1, -1)[0]
        capped = np.minimum(costs[points[:, 1].astype(int), points[:, 0].astype(int)], 252).astype(float)
        cost, clear = line_cost(costs, *points[0], *points[-1], resolution, weight, -1, -1)
        bound = _run_rounding(m, resolution, weight, to_go[0], float(np.abs(np.diff(capped)).sum()))
        assert abs(cost - (to_go[0] - to_go[-1])) <= bound / 4, (m, move, weight, resolution)
        worst = max(worst, abs(cost - (to_go[0] - to_go[-1])) / bound)
    assert worst > 0.0  # the lines do round differently: the bound is exercised, not vacuous


def reference_descend(field, costs, source, start, resolution, weight):
    """:func:`descend` as it was: every neighbour's edge checked before whether it lies downhill."""
    h, w = costs.shape
    scale, diagonal = weight / (2.0 * 252), math.sqrt(2.0) * resolution
    moves = [(0, 1), (0, -1), (1, 0), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)]
    r, c = start
    out = [(r, c)]
    while (r, c) != source and len(out) < h * w:
        best, best_k = field[r, c], -1
        for k, (dr, dc) in enumerate(moves):
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or (costs[nr, nc] >= 253 and (nr, nc) != source):
                continue
            if dr and dc and not (costs[r, nc] < 253 and costs[nr, c] < 253):
                continue
            step = diagonal if k >= 4 else resolution
            value = field[nr, nc] + step * (1.0 + scale * (float(costs[r, c]) + float(costs[nr, nc])))
            if field[nr, nc] < field[r, c] and value <= best + 1e-9 * (1.0 + best):
                best, best_k = value, k
        if best_k < 0:
            break
        r, c = r + moves[best_k][0], c + moves[best_k][1]
        out.append((r, c))
    return np.array(out, dtype=np.int64)


def test_descend_equals_the_plain_walk():
    course = get_course("test")
    planner = Planner(course.grid, ARTA)
    costs = planner._costs
    rng = np.random.default_rng(5)
    for goal in course.goal_array()[:4]:
        field = planner.goal_field(goal)
        values = field.values.copy()
        values[rng.random(values.shape) < 0.001] = np.nan  # a corrupted field: the walk stops the same way
        for values_here in (field.values, values):
            for _ in range(25):
                start = (int(rng.integers(0, costs.shape[0])), int(rng.integers(0, costs.shape[1])))
                for weight in (planner.config.cost_weight, 0.0):
                    got = descend(values_here, costs, *field.goal_cell, *start, course.grid.resolution, weight)
                    expected = reference_descend(values_here, costs, field.goal_cell, start,
                                                 course.grid.resolution, weight)
                    np.testing.assert_array_equal(got, expected)


def test_move_cost_equals_line_cost_for_every_grid_move():
    rng = np.random.default_rng(11)
    h, w = 6, 7
    moves = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)]
    for _ in range(300):
        costs = rng.choice([0, 17, 130, 252, 253, 254], (h, w)).astype(np.uint8)
        weight, resolution = float(rng.choice([0.0, 1.0, 5.0, 33.3])), float(rng.choice([0.05, 0.1, 0.37]))
        for row in range(-1, h + 1):  # from every cell and from just off the grid
            for col in range(-1, w + 1):
                # Exempt cells: none, the two cells of a move, a side cell, an off-grid side cell's flat index.
                exempts = [(-1, -1), (row * w + col, -1), (-1, rng.integers(0, h * w)), (row * w + col - w - 1, -1)]
                for dx, dy in moves:
                    for exempt_a, exempt_b in exempts:
                        args = (costs, col + 0.5, row + 0.5, col + dx + 0.5, row + dy + 0.5, resolution, weight,
                                int(exempt_a), int(exempt_b))
                        assert _move_cost(*args) == line_cost(*args), args[1:]
