"""Configuration-space reachability: conservative against exact geometry, and right about doors and turns."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lad.core.errors import UnreachableGoalError
from lad.core.geometry import points_in_polygon, rectangle, solid_outline
from lad.core.types import Pose2D
from lad.sim.collision import footprint_hits
from lad.sim.spec_yaml import get_spec
from lad.world.grid import OccupancyGrid
from lad.world.outline import trace_outlines
from lad.world.reachability import (
    ConfigurationSpace,
    _label_runs,
    _row_runs,
    _run_component,
    check_goals_reachable,
    linf_distance_to_polygon,
)

ARTA = get_spec("arta").footprint
RES = 0.05


def two_rooms(door: float, *, width: float = 10.0, height: float = 6.0) -> OccupancyGrid:
    """Two rooms side by side, joined by a doorway ``door`` metres wide in a 0.1 m wall at x = 5 m."""
    h, w = round(height / RES), round(width / RES)
    occ = np.zeros((h, w), np.int8)
    occ[:3], occ[-3:], occ[:, :3], occ[:, -3:] = 100, 100, 100, 100
    occ[:, w // 2:w // 2 + 2] = 100
    n = round(door / RES)
    occ[h // 2 - n // 2:h // 2 - n // 2 + n, w // 2:w // 2 + 2] = 0
    return OccupancyGrid(occ, RES)


def box_room(width: float, height: float | None = None) -> OccupancyGrid:
    """A room of ``width`` x ``height`` free metres inside 0.15 m walls (lower-left free corner at 0.15 m)."""
    nx, ny = round(width / RES), round((height or width) / RES)
    occ = np.full((ny + 6, nx + 6), 100, np.int8)
    occ[3:-3, 3:-3] = 0
    return OccupancyGrid(occ, RES)


def test_linf_distance_matches_dense_boundary_sampling():
    rng = np.random.default_rng(1)
    poly = np.array([[0.0, 0.0], [1.0, 0.2], [0.6, 1.0], [-0.2, 0.5]])
    points = rng.uniform(-1.0, 2.0, (300, 2))
    t = np.linspace(0.0, 1.0, 4001)[:, None]
    boundary = np.vstack([poly[i] + t * (poly[(i + 1) % 4] - poly[i]) for i in range(4)])
    brute = np.abs(points[:, None, :] - boundary[None]).max(axis=2).min(axis=1)
    brute = np.where(points_in_polygon(points, poly), 0.0, brute)
    assert np.allclose(linf_distance_to_polygon(points, poly), brute, atol=1e-3)


def test_footprint_orientation_front_versus_back():
    # ARTA reaches 0.80 m forward but only 0.30 m back: 0.5 m from a wall it hits facing it, not facing away.
    space = ConfigurationSpace.build(two_rooms(1.0), ARTA)
    assert space.pose_collides(Pose2D(5.0 - 0.5, 1.0, 0.0))
    assert not space.pose_collides(Pose2D(5.0 - 0.5, 1.0, math.pi))
    assert not space.pose_collides(Pose2D(5.0 - 0.9, 1.0, 0.0))


def test_free_configurations_are_collision_free_for_the_exact_footprint():
    """Every configuration the search calls free is free for the exact footprint anywhere in its cell and
    for every heading of its layer: the rasterisation is conservative and aligned."""
    grid = two_rooms(0.95)
    obstacles = np.vstack([trace_outlines(grid), solid_outline(rectangle(4.4, 1.0, 4.6, 1.3))])
    grid = OccupancyGrid.from_segments(obstacles, RES, bounds=(0.0, 0.0, 10.0, 6.0))
    space = ConfigurationSpace.build(grid, ARTA, n_headings=16)
    rng = np.random.default_rng(7)
    layers, rows, cols = np.nonzero(space.free)
    # Favour configurations near obstacles, where a mistake would show.
    near = space.grid.distance_field[rows, cols] < 1.2
    pick = rng.choice(np.flatnonzero(near), 3000)
    step = 2 * math.pi / 16
    for i in pick:
        k, rest = divmod(int(layers[i]), 2)
        yaw = k * step + (rng.uniform(0.0, step) if rest else 0.0)
        x = (cols[i] + rng.uniform(0.0, 1.0)) * RES
        y = (rows[i] + rng.uniform(0.0, 1.0)) * RES
        assert not footprint_hits(ARTA, np.array([x, y, yaw]), obstacles), (layers[i], x, y, yaw)


def test_minimum_door_passes_and_a_wider_footprint_is_refused():
    goals = {1: Pose2D(2.0, 3.0, 0.0), 2: Pose2D(8.0, 3.0, math.pi)}
    grid = two_rooms(0.95)
    check_goals_reachable(grid, ARTA, goals, "two rooms")
    wide = rectangle(-0.30, -0.48, 0.80, 0.48)  # 0.96 m wide, wider than the door
    with pytest.raises(UnreachableGoalError) as caught:
        check_goals_reachable(grid, wide, goals, "two rooms")
    message = str(caught.value)
    assert "two rooms" in message and "goals[2]" in message and "disconnected from goal 1" in message
    assert "[8.0, 3.0, 3.1416]" in message


def test_goal_in_collision_is_named():
    goals = {1: Pose2D(2.0, 3.0, 0.0), 2: Pose2D(4.6, 1.0, 0.0)}  # 0.4 m from the wall, facing it
    with pytest.raises(UnreachableGoalError, match=r"goals\[2\].*in collision"):
        check_goals_reachable(two_rooms(0.95), ARTA, goals, "two rooms")


def test_turning_in_place_needs_room():
    # Turning from north to south (rotating in place and shifting between rotations) needs a room wider
    # than the footprint's largest projection, sqrt(1.1^2 + 0.68^2) = 1.29 m for ARTA.
    def goals(x):
        return {1: Pose2D(x, 1.5, math.pi / 2), 2: Pose2D(x, 3.0, -math.pi / 2)}

    with pytest.raises(UnreachableGoalError, match=r"goals\[2\].*disconnected from goal 1"):
        check_goals_reachable(box_room(1.2, 4.0), ARTA, goals(0.75), "narrow room")
    space = check_goals_reachable(box_room(1.6, 4.0), ARTA, goals(0.95), "wide room")
    assert space.n_components == 1


def test_components_join_across_the_heading_wrap():
    free = np.zeros((4, 2, 6), bool)
    free[0, 0, 0:2], free[3, 0, 1:3] = True, True  # touching through the wrap: same component
    free[1, 1, 4] = True  # alone
    free[2, 0, 3:6], free[2, 1, 5] = True, True  # one component across two rows
    counts = np.zeros(8, np.int64)
    begins, ends, n = np.empty(16, np.int32), np.empty(16, np.int32), 0
    for layer in range(4):
        n = _row_runs(free[layer], counts[2 * layer:2 * layer + 2], begins, ends, n)
    row_starts = np.concatenate([[0], np.cumsum(counts)])
    component, count = _label_runs(row_starts, begins[:n], ends[:n], 4, 2)
    labels = [_run_component(row_starts, begins[:n], ends[:n], component, layer * 2 + r, c)
              for layer, r, c in [(0, 0, 1), (3, 0, 2), (1, 1, 4), (2, 0, 4), (2, 1, 5), (0, 0, 2), (1, 1, 3)]]
    assert count == 3
    assert labels[0] == labels[1] != labels[2] and labels[3] == labels[4] not in (labels[0], labels[2])
    assert labels[5] == labels[6] == 0


def test_layers_as_runs_equal_the_dense_labelling():
    # Components through runs are those of scipy's 3-D labelling of the dense layers, wrap joined.
    from scipy import ndimage

    space = ConfigurationSpace.build(two_rooms(1.05), ARTA, n_headings=8)
    free = space.free
    raw, _ = ndimage.label(free, structure=ndimage.generate_binary_structure(3, 1))
    pairs = {(int(a), int(b)) for a, b in zip(raw[-1][free[-1] & free[0]], raw[0][free[-1] & free[0]], strict=True)}
    rng = np.random.default_rng(0)
    cells = np.argwhere(free)[rng.integers(0, int(free.sum()), 400)]
    ours = [space.component_at(*c) for c in cells.tolist()]
    theirs = [int(raw[tuple(c)]) for c in cells.tolist()]
    for i in range(len(cells)):
        for j in range(i + 1, len(cells)):
            if theirs[i] == theirs[j] or (theirs[i], theirs[j]) in pairs or (theirs[j], theirs[i]) in pairs:
                assert ours[i] == ours[j]
    assert space.n_components >= 1 and all(ours)


def test_coarser_search_is_more_conservative():
    fine = ConfigurationSpace.build(two_rooms(1.05), ARTA, n_headings=16)
    coarse = ConfigurationSpace.build(two_rooms(1.05), ARTA, n_headings=16, resolution=0.1)
    # Every coarse free cell covers 2 x 2 fine cells that are all free.
    h, w = fine.free.shape[1:]
    blocks = fine.free[:, :h // 2 * 2, :w // 2 * 2].reshape(32, h // 2, 2, w // 2, 2).all(axis=(2, 4))
    assert not np.any(coarse.free[:, :h // 2, :w // 2] & ~blocks)


@settings(max_examples=25, deadline=None)
@given(st.floats(0.0, 2 * math.pi), st.floats(-0.02, 0.02), st.floats(-0.02, 0.02))
def test_component_does_not_depend_on_how_the_yaw_is_written(yaw, dx, dy):
    space = _open_space()
    a = space.component_of(Pose2D(3.0 + dx, 3.0 + dy, yaw))
    b = space.component_of(Pose2D(3.0 + dx, 3.0 + dy, yaw - 2 * math.pi))
    assert a == b != 0


_OPEN: list[ConfigurationSpace] = []


def _open_space() -> ConfigurationSpace:
    if not _OPEN:
        _OPEN.append(ConfigurationSpace.build(box_room(6.0), ARTA, n_headings=16))
    return _OPEN[0]
