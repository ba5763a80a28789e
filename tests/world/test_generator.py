"""Procedural generators: deterministic, exact geometry, wide enough doorways, reachable goals."""

from __future__ import annotations

import numpy as np
import pytest

from lad.core.errors import CourseError, UnreachableGoalError
from lad.core.geometry import rectangle
from lad.sim.spec_yaml import get_spec
from lad.world.generator import GENERATORS, generate
from lad.world.grid import OccupancyGrid
from lad.world.outline import check_closed, outline_loops
from lad.world.reachability import check_goals_reachable

KINDS = GENERATORS.names()


@pytest.fixture(scope="module")
def layouts():
    """The default layout (seed 0) of every generator, generated once for this module."""
    return {kind: generate(kind, 0) for kind in KINDS}


def shortest_free_run(obstacle: np.ndarray) -> int:
    """[cells] the shortest run of free cells with an obstacle at both ends, along rows or columns."""
    best = np.iinfo(np.int64).max
    for mask in (obstacle, obstacle.T):
        for line in mask:
            gaps = np.diff(np.flatnonzero(line)) - 1
            gaps = gaps[gaps > 0]
            if len(gaps):
                best = min(best, int(gaps.min()))
    return int(best)


def test_the_five_generators_are_registered():
    assert set(KINDS) == {"corridor_rooms", "open_office", "hallway_loop", "cluttered_room", "apartment"}


@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_same_layout_bit_for_bit(kind, layouts):
    again = generate(kind, 0)
    first = layouts[kind]
    assert again.segments.tobytes() == first.segments.tobytes()
    assert np.array_equal(again.grid.occupancy, first.grid.occupancy)
    assert again.goals == first.goals and again.labels == first.labels


@pytest.mark.parametrize("kind", ["corridor_rooms", "cluttered_room"])
def test_other_seeds_give_other_layouts(kind, layouts):
    assert not np.array_equal(generate(kind, 1).grid.occupancy, layouts[kind].grid.occupancy)


def test_generators_build_physically_different_places(layouts):
    grids = {k: layout.grid.occupancy != 0 for k, layout in layouts.items()}
    for a in KINDS:
        for b in KINDS:
            if a < b:
                ga, gb = grids[a], grids[b]
                if ga.shape == gb.shape:
                    assert np.mean(ga != gb) > 0.05, (a, b)


@pytest.mark.parametrize("kind", KINDS)
def test_outline_is_exact_closed_and_merged(kind, layouts):
    layout = layouts[kind]
    w, h = layout.params.width, layout.params.height
    check_closed(layout.segments, kind)
    # The outline rasterises back to the very same cells: segments are the single source of truth.
    again = OccupancyGrid.from_segments(layout.segments, 0.05, bounds=(0.0, 0.0, w, h))
    assert again.equals(layout.grid)
    # Every straight run is one segment: consecutive segments of a loop never continue in one direction.
    for loop in outline_loops(layout.segments):
        d = loop[:, 2:4] - loop[:, 0:2]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        assert np.all(np.abs(np.sum(d * np.roll(d, -1, axis=0), axis=1) - 1.0) > 1e-9)
    # One closed outer wall around everything.
    border = {(0.0, 0.0, w, 0.0), (w, 0.0, w, h), (w, h, 0.0, h), (0.0, h, 0.0, 0.0)}
    assert border <= {tuple(row) for row in np.round(layout.segments, 9).tolist()}


def test_corridor_rooms_is_the_benchmark_scene(layouts):
    layout = layouts["corridor_rooms"]
    assert (layout.params.width, layout.params.height) == (20.0, 20.0)
    assert 150 <= len(layout.segments) <= 250


@pytest.mark.parametrize("kind", KINDS)
def test_no_gap_is_narrower_than_a_doorway(kind, layouts):
    layout = layouts[kind]
    passage = round(layout.params.passage / 0.05)
    assert passage == 19  # 0.70 m vehicle + 0.25 m margin
    assert shortest_free_run(layout.grid.occupancy != 0) >= passage


def test_cluttered_room_has_passages_exactly_at_the_minimum(layouts):
    assert shortest_free_run(layouts["cluttered_room"].grid.occupancy != 0) == 19


def test_door_margin_widens_every_gap():
    layout = generate("corridor_rooms", 4, vehicle_width=0.6, door_margin=0.55)
    assert shortest_free_run(layout.grid.occupancy != 0) >= round(1.15 / 0.05)


@pytest.mark.parametrize("kind", KINDS)
def test_goals_are_many_labelled_and_reachable_for_arta(kind, layouts):
    layout = layouts[kind]
    assert len(layout.goals) >= 8
    assert sorted(layout.goals) == list(range(1, len(layout.goals) + 1))
    assert all(layout.labels[g] for g in layout.goals)
    check_goals_reachable(layout.grid, get_spec("arta").footprint, layout.goals, kind)


def test_a_footprint_wider_than_the_doors_cannot_reach_the_rooms():
    too_wide = rectangle(-0.3, -0.5, 0.8, 0.5)  # 1.0 m > the 0.95 m doorways
    with pytest.raises(UnreachableGoalError, match="disconnected from goal"):
        generate("corridor_rooms", 0, footprint=too_wide)


def test_bad_generator_and_parameters_are_named():
    with pytest.raises(CourseError, match=r"map\.generator = 'maze'.*corridor_rooms"):
        generate("maze", 0)
    with pytest.raises(CourseError, match=r"map\.rooms = 3: unknown parameter.*corridor_width"):
        generate("corridor_rooms", 0, rooms=3)
    with pytest.raises(CourseError, match=r"map\.width = -5"):
        generate("corridor_rooms", 0, width=-5)
    with pytest.raises(CourseError, match=r"map\.height = 8"):
        generate("corridor_rooms", 0, height=8.0)
    with pytest.raises(CourseError, match=r"map\.seed = -1"):
        generate("apartment", -1)
