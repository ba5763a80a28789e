"""Global planner: the wavefront equals a reference Dijkstra, and its paths are drivable, short and typed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from lad.control import planner as planner_module
from lad.control.costmap import INSCRIBED, LETHAL, CostmapConfig, build_costmap
from lad.control.planner import (
    NoPathError,
    Planner,
    PlannerConfig,
    Replanner,
    closest_point_on_path,
    distance_to_path,
    path_length,
    point_along_path,
)
from lad.control.wavefront import cost_to_go, line_cost
from lad.core.errors import ConfigError, LadError
from lad.core.geometry import point_segment_distance
from lad.core.types import Pose2D
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course, list_courses
from lad.world.grid import OccupancyGrid

ARTA = get_spec("arta").footprint
RES = 0.05
SQUARE = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])  # inscribed radius 0.1 m


# -- references -----------------------------------------------------------------------------------------
def reference_cost_to_go(costs: np.ndarray, source: tuple[int, int], resolution: float, weight: float) -> np.ndarray:
    """scipy's Dijkstra on the graph the planner documents, built edge by edge in plain Python."""
    h, w = costs.shape
    passable = costs < INSCRIBED
    node_ok = passable.copy()
    node_ok[source] = costs[source] <= INSCRIBED
    rows, cols, weights = [], [], []
    for r in range(h):
        for c in range(w):
            if not node_ok[r, c]:
                continue
            for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
                nr, nc = r + dr, c + dc
                if not (0 <= nr < h and 0 <= nc < w and node_ok[nr, nc]):
                    continue
                if not (passable[r, c] or passable[nr, nc]):  # only the source may be untraversable
                    continue
                if dr and dc and not (passable[r, nc] and passable[nr, c]):
                    continue
                length = resolution * (math.sqrt(2.0) if dr and dc else 1.0)
                rows.append(r * w + c)
                cols.append(nr * w + nc)
                weights.append(length * (1.0 + weight * (float(costs[r, c]) + float(costs[nr, nc])) / 504.0))
    graph = coo_matrix((weights, (rows, cols)), shape=(h * w, h * w)).tocsr()
    return dijkstra(graph, directed=False, indices=source[0] * w + source[1]).reshape(h, w)


def crosses(path: np.ndarray, segments: np.ndarray) -> bool:
    """Whether any edge of a polyline ``(K, 2)`` meets any segment ``(N, 4)`` (touching counts)."""
    p, q = path[:-1, None, :], path[1:, None, :]  # (K-1, 1, 2)
    a, b = segments[None, :, :2], segments[None, :, 2:]  # (1, N, 2)

    def orient(u, v, w):
        return np.sign((v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1])
                       - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0]))

    proper = (orient(p, q, a) * orient(p, q, b) <= 0) & (orient(a, b, p) * orient(a, b, q) <= 0)
    # Collinear pairs pass the sign test without overlapping; require overlapping bounding boxes as well.
    boxes = ((np.minimum(p[..., 0], q[..., 0]) <= np.maximum(a[..., 0], b[..., 0]))
             & (np.minimum(a[..., 0], b[..., 0]) <= np.maximum(p[..., 0], q[..., 0]))
             & (np.minimum(p[..., 1], q[..., 1]) <= np.maximum(a[..., 1], b[..., 1]))
             & (np.minimum(a[..., 1], b[..., 1]) <= np.maximum(p[..., 1], q[..., 1])))
    return bool((proper & boxes).any())


def off_traversable(planner: Planner, path: np.ndarray, step: float = 0.01) -> int:
    """How many points sampled every ``step`` [m] along the path lie on untraversable cells, outside the cells
    the path starts and ends in."""
    pieces = [a + np.linspace(0.0, 1.0, max(2, int(np.hypot(*(b - a)) / step) + 1))[:, None] * (b - a)
              for a, b in zip(path[:-1], path[1:], strict=True)]
    samples = np.concatenate(pieces)
    rows, cols, inside = planner.grid.cell_of(samples)
    ends = planner.grid.cell_of(path[[0, -1]])
    own = ((rows == ends[0][0]) & (cols == ends[1][0])) | ((rows == ends[0][1]) & (cols == ends[1][1]))
    bad = ~inside | (planner.costmap.costs[rows, cols] >= INSCRIBED)
    return int(np.count_nonzero(bad & ~own))


def walled_grid(size: int = 60) -> OccupancyGrid:
    """An empty square room (walls 2 cells thick) with a closed 20 x 20 cell box in its middle."""
    occ = np.zeros((size, size), np.int8)
    occ[:2], occ[-2:], occ[:, :2], occ[:, -2:] = 100, 100, 100, 100
    lo, hi = size // 2 - 10, size // 2 + 10
    occ[lo:hi, lo:hi] = 100
    occ[lo + 2:hi - 2, lo + 2:hi - 2] = 0
    return OccupancyGrid(occ, RES)


# -- the wavefront --------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.integers(3, 12), st.integers(3, 12), st.integers(0, 2**32 - 1), st.floats(0.0, 5.0),
       st.floats(0.0, 0.6))
def test_field_equals_reference_dijkstra(h, w, seed, weight, blocked):
    rng = np.random.default_rng(seed)
    costs = rng.integers(0, 253, (h, w)).astype(np.uint8)
    costs[rng.random((h, w)) < blocked] = rng.choice([INSCRIBED, LETHAL])
    source = (int(rng.integers(h)), int(rng.integers(w)))
    if costs[source] == LETHAL:
        costs[source] = INSCRIBED  # the source may lie in the inscribed zone, never on an obstacle
    field = cost_to_go(costs, source[0], source[1], RES, weight)
    expected = reference_cost_to_go(costs, source, RES, weight)
    assert np.array_equal(np.isinf(field), np.isinf(expected))
    np.testing.assert_allclose(field[np.isfinite(field)], expected[np.isfinite(expected)], rtol=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_goal_field_on_a_random_grid_equals_reference(seed):
    rng = np.random.default_rng(seed)
    occ = np.where(rng.random((16, 20)) < 0.08, 100, 0).astype(np.int8)
    occ[rng.random((16, 20)) < 0.02] = -1
    planner = Planner(OccupancyGrid(occ, RES), SQUARE)
    free = np.argwhere(planner.costmap.costs < INSCRIBED)
    if len(free) == 0:
        return
    r, c = free[rng.integers(len(free))]
    field = planner.goal_field(planner.grid.grid_to_map([[c + 0.5, r + 0.5]])[0])
    expected = reference_cost_to_go(planner.costmap.costs, (int(r), int(c)), RES, planner.config.cost_weight)
    assert np.array_equal(np.isinf(field.values), np.isinf(expected))
    np.testing.assert_allclose(field.values[np.isfinite(expected)], expected[np.isfinite(expected)], rtol=1e-12)


def test_costmap_follows_the_ros_inflation_formula():
    occ = np.zeros((40, 40), np.int8)
    occ[20, 20] = 100
    occ[5, 5] = -1
    grid = OccupancyGrid(occ, RES)
    config = CostmapConfig(inscribed_radius=0.2, inflation_radius=0.6, cost_scaling_factor=4.0)
    costmap = build_costmap(grid, SQUARE, config)
    rr, cc = np.mgrid[0:40, 0:40]
    d = np.full((40, 40), np.inf)
    for r, c in np.argwhere(occ != 0):
        d = np.minimum(d, np.hypot(rr - r, cc - c) * RES)
    d = np.minimum(d, np.minimum.reduce([rr + 1, cc + 1, 40 - rr, 40 - cc]) * RES)  # beyond the border
    expected = np.where(d <= 0.6 + 1e-9, np.floor(252 * np.exp(-4.0 * np.maximum(d - 0.2, 0.0))), 0)
    expected = np.where(d <= 0.2 + 1e-9, 253, expected)
    expected = np.where(d == 0, 254, expected)
    np.testing.assert_array_equal(costmap.costs, expected.astype(np.uint8))
    assert costmap.costs[5, 5] == LETHAL  # unknown cells are obstacles
    assert build_costmap(grid, ARTA).inscribed_radius == pytest.approx(0.30)


# -- paths on the built-in courses ----------------------------------------------------------------------
@pytest.mark.parametrize("name", [e.name for e in list_courses()])
def test_every_goal_is_plannable_from_every_other_goal(name):
    course = get_course(name)
    planner = Planner(course.grid, ARTA)
    shortest = Planner(course.grid, ARTA, PlannerConfig(cost_weight=0.0))
    goals = course.goal_array()
    spacing = planner.config.waypoint_spacing
    for i, start in enumerate(goals):
        for j, goal in enumerate(goals):
            if i == j:
                continue
            path = planner.plan(start, goal)
            assert path.dtype == np.float64 and path.ndim == 2 and path.shape[1] == 2
            np.testing.assert_array_equal(path[0], start[:2])
            np.testing.assert_array_equal(path[-1], goal[:2])
            assert np.hypot(*np.diff(path, axis=0).T).max() <= spacing + 1e-9
            assert not crosses(path, course.segments), (i, j)
            assert off_traversable(planner, path) == 0, (i, j)
            geodesic = float(shortest.goal_field(goal).cost_to_go(start[None, :2])[0])
            length = path_length(path)
            assert np.hypot(*(goal[:2] - start[:2])) - 1e-9 <= length <= 1.35 * geodesic + 2 * RES, (i, j)


def test_shortcutting_never_makes_a_path_costlier_than_the_wavefront():
    course = get_course("test")
    planner = Planner(course.grid, ARTA)
    goals = course.goal_array()
    for start, goal in zip(goals[:-1], goals[1:], strict=True):
        path = planner.plan(start, goal)
        g = planner.grid.map_to_grid(path)
        total = sum(line_cost(planner.costmap.costs, *a, *b, RES, planner.config.cost_weight, -1, -1)[0]
                    for a, b in zip(g[:-1], g[1:], strict=True))
        to_go = planner.goal_field(goal).cost_to_go(start[None, :2])[0]
        assert total <= to_go + 2 * 1.5 * RES * (1 + planner.config.cost_weight)  # + the two partial cells


def test_shortest_paths_are_nearly_straight_in_an_empty_room():
    occ = np.zeros((80, 120), np.int8)
    occ[:2], occ[-2:], occ[:, :2], occ[:, -2:] = 100, 100, 100, 100
    planner = Planner(OccupancyGrid(occ, RES), SQUARE, PlannerConfig(cost_weight=0.0))
    start, goal = np.array([0.7, 0.9, 0.0]), np.array([5.1, 3.2, 0.0])
    path = planner.plan(start, goal)
    assert path_length(path) == pytest.approx(np.hypot(*(goal[:2] - start[:2])), rel=1e-3)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_paths_on_random_grids_stay_traversable_or_fail_typed(seed):
    rng = np.random.default_rng(seed)
    occ = np.zeros((30, 40), np.int8)
    for _ in range(int(rng.integers(0, 8))):  # random boxes
        r, c = rng.integers(0, 30), rng.integers(0, 40)
        occ[r:r + rng.integers(1, 10), c:c + rng.integers(1, 10)] = rng.choice([100, -1])
    planner = Planner(OccupancyGrid(occ, RES, Pose2D(-1.0, 2.0, float(rng.uniform(-np.pi, np.pi)))), SQUARE)
    free = np.argwhere(planner.costmap.costs < INSCRIBED)
    if len(free) < 2:
        return
    (r0, c0), (r1, c1) = free[rng.choice(len(free), 2, replace=False)]
    start, goal = planner.grid.grid_to_map(np.array([[c0, r0], [c1, r1]]) + rng.uniform(0.0, 1.0, (2, 2)))
    if not np.isfinite(planner.goal_field(goal).cost_to_go(start[None])[0]):
        with pytest.raises(NoPathError, match="cannot be reached"):
            planner.plan(start, goal)
        return
    path = planner.plan(start, goal)
    np.testing.assert_array_equal(path[[0, -1]], [start, goal])
    assert off_traversable(planner, path) == 0


# -- caching, typed failures, the start near a wall -----------------------------------------------------
def test_fields_are_cached_per_goal_cell(monkeypatch):
    course = get_course("test")
    planner = Planner(course.grid, ARTA)
    calls = []
    real = planner_module.cost_to_go
    monkeypatch.setattr(planner_module, "cost_to_go", lambda *a: calls.append(a) or real(*a))
    cell = np.floor(planner.grid.map_to_grid(course.goals[3].as_array()[None, :2])) + 0.5
    goal = np.append(planner.grid.grid_to_map(cell)[0], 0.0)  # the centre of goal 3's cell
    first = planner.goal_field(goal)
    assert planner.goal_field(goal + [0.02, -0.02, 1.0]) is first  # same cell, any yaw
    planner.plan(course.goals[5].as_array(), goal)
    planner.plan(course.goals[7].as_array(), goal)
    assert len(calls) == 1


def test_the_cache_drops_the_least_recently_used_field():
    course = get_course("test")
    planner = Planner(course.grid, ARTA, PlannerConfig(max_cached_fields=2))
    a, b, c = (course.goals[k].as_array() for k in (1, 2, 3))
    field_a = planner.goal_field(a)
    planner.goal_field(b)
    assert planner.goal_field(a) is field_a
    planner.goal_field(c)  # drops b
    assert planner.goal_field(a) is field_a
    assert planner.goal_field(b) is not None and planner.goal_field(c) is not None


def test_a_walled_in_goal_raises_no_path_error():
    grid = walled_grid()
    planner = Planner(grid, SQUARE)
    inside, outside = np.array([1.5, 1.5, 0.0]), np.array([0.4, 0.4, 0.0])
    with pytest.raises(NoPathError, match="cannot be reached") as caught:
        planner.plan(outside, inside)
    assert isinstance(caught.value, LadError)
    np.testing.assert_array_equal(caught.value.goal[:2], inside[:2])
    with pytest.raises(NoPathError):
        planner.plan(inside, outside)
    assert planner.plan(outside, [2.6, 2.6, 0.0])[-1].tolist() == [2.6, 2.6]


@pytest.mark.parametrize(("pose", "goal", "reason"), [
    ([0.4, 0.4, 0.0], [1.0, 1.0, 0.0], "obstacle"),  # the goal lies on the central box's wall
    ([-1.0, 0.4, 0.0], [0.4, 0.4, 0.0], "outside the map"),
    ([0.4, 0.4, 0.0], [9.0, 0.4, 0.0], "outside the map"),
    ([1.0, 1.0, 0.0], [0.4, 0.4, 0.0], "walled in"),
])
def test_impossible_requests_raise_typed_errors(pose, goal, reason):
    with pytest.raises(NoPathError, match=reason):
        Planner(walled_grid(), SQUARE, PlannerConfig(start_tolerance=0.05)).plan(pose, goal)


@pytest.mark.parametrize("bad", [[np.nan, 0.4, 0.0], [0.4, np.inf, 0.0], [0.4], [0.4, 0.4, 0.0, 1.0]])
def test_a_non_finite_or_misshapen_pose_or_goal_is_a_config_error(bad):
    planner = Planner(walled_grid(), SQUARE)
    for pose, goal in ((bad, [0.4, 0.4, 0.0]), ([0.4, 0.4, 0.0], bad)):
        with pytest.raises(ConfigError, match="a finite pose"):
            planner.plan(pose, goal)
    with pytest.raises(ConfigError, match="a finite pose"):
        planner.goal_field(bad)
    assert planner.plan([0.4, 0.4, np.nan], [2.6, 2.6])[-1].tolist() == [2.6, 2.6]  # yaw is not used


def test_a_start_in_the_inscribed_zone_descends_from_a_traversable_neighbour():
    grid = walled_grid()
    planner = Planner(grid, SQUARE)
    pose = np.array([0.17, 1.0, 0.0])  # 0.07 m from the left wall's cells: inside the 0.1 m inscribed radius
    assert planner.costmap.cost_at(pose[None, :2])[0] == INSCRIBED
    path = planner.plan(pose, [2.6, 0.4, 0.0])
    np.testing.assert_array_equal(path[0], pose[:2])
    # It leaves the inscribed zone by the shortest way out and stays out.
    samples = np.concatenate([a + np.linspace(0, 1, 50)[:, None] * (b - a)
                              for a, b in zip(path[:-1], path[1:], strict=True)])
    blocked = planner.costmap.cost_at(samples) >= INSCRIBED
    assert not (planner.costmap.cost_at(samples) == LETHAL).any()
    assert np.hypot(*(samples[blocked] - pose[:2]).T).max() <= 1.5 * math.sqrt(2.0) * RES
    near_wall = np.array([2.83, 0.4, 0.0])  # a goal inside the inscribed zone of the right wall is reached too
    assert planner.costmap.cost_at(near_wall[None, :2])[0] == INSCRIBED
    np.testing.assert_array_equal(planner.plan(pose, near_wall)[-1], near_wall[:2])


def test_batch_plans_equal_single_plans():
    course = get_course("validation")
    planner = Planner(course.grid, ARTA)
    goals = course.goal_array()
    paths = planner.plan_batch(goals[:4], goals[4:8])
    for path, start, goal in zip(paths, goals[:4], goals[4:8], strict=True):
        np.testing.assert_array_equal(path, planner.plan(start, goal))


@pytest.mark.parametrize(("config", "kwargs", "bad"), [
    (PlannerConfig, {"cost_weight": -1.0}, "cost_weight = -1.0"),
    (PlannerConfig, {"waypoint_spacing": 0.0}, "waypoint_spacing = 0.0"),
    (PlannerConfig, {"max_cached_fields": 0}, "max_cached_fields = 0"),
    (CostmapConfig, {"cost_scaling_factor": -2.0}, "cost_scaling_factor = -2.0"),
    (CostmapConfig, {"inscribed_radius": 0.5, "inflation_radius": 0.2}, "inflation_radius = 0.2"),
])
def test_bad_configs_are_rejected_quoting_the_value(config, kwargs, bad):
    with pytest.raises(ConfigError, match=bad):
        config(**kwargs)


# -- path geometry --------------------------------------------------------------------------------------
@settings(max_examples=80, deadline=None)
@given(st.integers(1, 12), st.integers(1, 30), st.integers(0, 2**32 - 1))
def test_distance_to_path_equals_brute_force(k, n, seed):
    rng = np.random.default_rng(seed)
    path = rng.uniform(-3, 3, (k, 2))
    if k > 2:
        path[1] = path[2]  # a zero-length segment
    points = rng.uniform(-4, 4, (n, 2))
    segments = np.hstack([path[:-1], path[1:]]) if k > 1 else np.hstack([path, path])
    expected = point_segment_distance(points, segments).min(axis=1)
    np.testing.assert_allclose(distance_to_path(points, path), expected, atol=1e-12)
    for point in points[:5]:
        index, closest, arc = closest_point_on_path(point, path)
        assert 0 <= index < max(k - 1, 1)
        assert np.hypot(*(point - closest)) == pytest.approx(distance_to_path(point[None], path)[0], abs=1e-12)
        np.testing.assert_allclose(point_along_path(path, arc), closest, atol=1e-9)


def test_point_along_path_clamps_to_the_ends():
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    np.testing.assert_array_equal(point_along_path(path, -1.0), path[0])
    np.testing.assert_array_equal(point_along_path(path, 10.0), path[-1])
    np.testing.assert_allclose(point_along_path(path, 1.5), [1.0, 0.5])
    assert closest_point_on_path([2.0, 1.0], path)[0] == 1


# -- replanning -----------------------------------------------------------------------------------------
def test_replanner_replans_once_per_period_or_on_a_new_goal():
    course = get_course("test")
    replanner = Replanner(Planner(course.grid, ARTA), period=1.0)
    a, b, c = (course.goals[k].as_array() for k in (1, 2, 3))
    assert replanner.due(0.0)
    first = replanner.update(0.0, a, b)
    assert not replanner.due(0.5, b) and replanner.update(0.5, c, b) is first  # held between replans
    assert replanner.due(0.5, c)  # a new goal replans at once
    assert replanner.due(1.0, b)
    moved = replanner.update(1.0, c, b)
    np.testing.assert_array_equal(moved[0], c[:2])
    replanner.update(2.0, [-5.0, -5.0, 0.0], b)  # off the map: keep the last path to this goal
    assert replanner.path is moved and replanner.failed_replans == 1
    replanner.reset()
    with pytest.raises(NoPathError):
        replanner.update(2.1, [-5.0, -5.0, 0.0], b)


def test_field_cache_keeps_within_its_memory_budget_and_plans_the_same():
    # A large map's fields are 8 bytes a cell: the cache keeps only as many as its budget holds, and a field
    # dropped and computed again gives the same plans.
    course = get_course("test")
    footprint = get_spec("arta").footprint
    goals = np.array([g.as_array() for g in course.goals.values()])
    per_field = 8 * course.grid.shape[0] * course.grid.shape[1] / 1e6  # [MB]
    small = Planner(course.grid, footprint, PlannerConfig(max_cached_megabytes=2.5 * per_field))
    large = Planner(course.grid, footprint)
    assert small.field_capacity == 2 and large.field_capacity == min(64, int(64.0 // per_field))
    small.precompute(goals)
    assert len(small._fields) == 2
    for start, goal in zip(goals, np.roll(goals, 1, axis=0), strict=True):
        np.testing.assert_array_equal(small.plan(start, goal), large.plan(start, goal))
        assert len(small._fields) <= 2
