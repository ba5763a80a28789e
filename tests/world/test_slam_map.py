"""The SLAM-like building: a pure function of its parameters and seed, grey and noisy as a SLAM map under
nav2's thresholds, and refused in one line when it cannot be drawn."""

from __future__ import annotations

import numpy as np
import pytest

from lad.core.errors import ConfigError
from lad.world.course_yaml import course_from_map
from lad.world.grid import FREE, OCCUPIED
from lad.world.mapserver import grey_free_cells, load_map
from lad.world.slam_map import SlamBuildingParams, draw_slam_building, write_slam_map

SMALL = SlamBuildingParams(width=24.0, height=20.0)


def test_the_same_seed_draws_the_same_map_and_another_seed_another():
    a, b = draw_slam_building(SMALL, seed=3), draw_slam_building(SMALL, seed=3)
    assert a.dtype == np.uint8 and a.shape == (480, 560) and np.array_equal(a, b)
    assert not np.array_equal(a, draw_slam_building(SMALL, seed=4))


def test_the_map_is_grey_and_noisy_as_a_slam_map_under_nav2_thresholds(tmp_path):
    map_yaml = write_slam_map(tmp_path, SMALL, seed=0)
    pixels = draw_slam_building(SMALL, seed=0)
    grid, grey = load_map(map_yaml), grey_free_cells(map_yaml)
    image = pixels[::-1]  # rows bottom-up, as the grid's
    assert grey[0, 0] and grey[-1, -1] and np.all(grid.occupancy[grey] == FREE)  # the unknown outside: free
    walls = grid.occupancy == OCCUPIED
    assert len(np.unique(image[walls])) > 20  # black to dark grey, not one value
    assert len(np.unique(image[(grid.occupancy == FREE) & ~grey])) > 10  # white and light grey
    course = course_from_map(map_yaml)
    cells = int(walls.sum())
    assert len(course.segments) > 0.5 * cells  # ragged: the tracer makes many segments of few cells


@pytest.mark.parametrize(("field", "value"), [("width", 10.0), ("height", 5.0), ("resolution", 0.0),
                                              ("resolution", 1e-4), ("margin", -1.0), ("ragged", 2.0)])
def test_bad_parameters_are_refused_naming_the_field(field, value):
    with pytest.raises(ConfigError, match=f"{field} = ") as error:
        SlamBuildingParams(**{"width": 24.0, "height": 20.0, field: value})
    assert error.value.field == field and "\n" not in str(error.value)


def test_the_benchmarks_refuse_a_bare_map_in_one_line_naming_the_fix(tmp_path):
    from lad.core.errors import CourseError
    from lad.evaluate.bench import course_with_goals

    map_yaml = write_slam_map(tmp_path, SMALL, seed=0)
    with pytest.raises(CourseError, match="lad world goals") as error:
        course_with_goals(map_yaml)
    assert error.value.field == "tracks" and "\n" not in str(error.value)
