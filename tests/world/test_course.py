"""Courses: the YAML format, its validation errors, round trips and random goal sequences."""

from __future__ import annotations

import collections

import numpy as np
import pytest
import yaml

from lad.core.errors import CourseError
from lad.core.geometry import rectangle, solid_outline
from lad.core.types import Pose2D
from lad.world.course import (
    Course,
    course_from_layout,
    export_course,
    load_course,
    random_track,
    save_course,
    segment_set,
)
from lad.world.generator import generate


def room_segments() -> np.ndarray:
    """A 6 x 4 m room with 0.2 m walls (outer square counter-clockwise, inner hole clockwise) and a pillar."""
    outer = solid_outline(rectangle(0.0, 0.0, 6.0, 4.0))
    hole = solid_outline(rectangle(0.2, 0.2, 5.8, 3.8))[::-1][:, [2, 3, 0, 1]]
    pillar = solid_outline(rectangle(2.8, 1.8, 3.2, 2.2))
    return np.vstack([outer, hole, pillar])


def course_dict(**changes) -> dict:
    data = {
        "name": "room",
        "description": "a room with a pillar",
        "map": {"segments": room_segments().tolist(), "resolution": 0.05},
        "goals": {1: [1.0, 1.0, 0.0], 2: {"pose": [5.0, 3.0, 3.14159], "label": "far corner"}, 3: [1.0, 3.0, -1.5]},
        "tracks": {1: [1, 2, 3, 1], 2: [3, 2]},
    }
    data.update(changes)
    return {k: v for k, v in data.items() if v is not None}


def write(tmp_path, data, name="course.yaml"):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def test_inline_course_loads_with_goals_labels_and_tracks(tmp_path):
    course = load_course(write(tmp_path, course_dict()))
    assert course.name == "room" and course.goal_ids == (1, 2, 3)
    assert course.goals[2] == Pose2D(5.0, 3.0, 3.14159)
    assert course.labels == {2: "far corner"}
    assert course.tracks == {1: (1, 2, 3, 1), 2: (3, 2)}
    assert course.grid.shape == (80, 120) and course.map_source.kind == "inline"
    assert segment_set(course.segments) == segment_set(room_segments())
    assert course.source == str(tmp_path / "course.yaml")


def test_goals_may_be_a_list_of_mappings(tmp_path):
    listed = course_dict(goals=[{"id": 1, "pose": [1.0, 1.0, 0.0]},
                                {"id": 2, "pose": [5.0, 3.0, 3.14159], "label": "far corner"},
                                {"id": 3, "pose": [1.0, 3.0, -1.5]}])
    assert load_course(write(tmp_path, listed)).equals(load_course(write(tmp_path, course_dict(), "b.yaml")))


BAD_COURSES = [
    ("not a mapping", [1, 2, 3], r": the file is not a mapping"),
    ("missing goals", course_dict(goals=None), r"course\.yaml: goals is missing"),
    ("missing map", course_dict(map=None), r"map is missing"),
    ("unknown field", {**course_dict(), "colour": "red"}, r"colour = 'red': unknown field; expected one of"),
    ("name not text", course_dict(name=12), r"name = 12"),
    ("two map forms", course_dict(map={"segments": [], "generator": "apartment"}), r"map = .*several map forms"),
    ("unknown generator", course_dict(map={"generator": "maze", "seed": 1}),
     r"map\.generator = 'maze'; expected one of: corridor_rooms, open_office"),
    ("generator without seed", course_dict(map={"generator": "apartment"}), r"map\.seed is missing"),
    ("unknown generator parameter", course_dict(map={"generator": "apartment", "seed": 1, "floors": 2}),
     r"map\.floors = 2: unknown parameter"),
    ("missing map file", course_dict(map={"map_server": "nowhere.yaml"}), r"map\.map_server = 'nowhere\.yaml'"),
    ("pose of two numbers", course_dict(goals={1: [1.0, 1.0], 2: [5.0, 3.0, 0.0]}),
     r"goals\[1\]\.pose = \[1\.0, 1\.0\]; expected \[x, y, yaw\]"),
    ("pose with text", course_dict(goals={1: [1.0, "one", 0.0]}), r"goals\[1\]\.pose = \[1\.0, 'one', 0\.0\]"),
    ("pose not finite", course_dict(goals={1: [1.0, float("nan"), 0.0]}), r"goals\[1\]\.pose = \[1\.0, nan"),
    ("goal id zero", course_dict(goals={0: [1.0, 1.0, 0.0]}), r"goals\[0\] = 0; expected a goal id"),
    ("duplicate listed id", course_dict(goals=[{"id": 1, "pose": [1, 1, 0]}, {"id": 1, "pose": [2, 1, 0]}]),
     r"goals\[1\]\.id = 1: duplicate goal id"),
    ("goal outside the map", course_dict(goals={1: [1.0, 1.0, 0.0], 2: [7.0, 1.0, 0.0]}),
     r"goals\[2\] = \[7\.0, 1\.0, 0\.0\]: outside the map; expected .*x in \[0, 6\]"),
    ("goal inside a wall", course_dict(goals={1: [1.0, 1.0, 0.0], 2: [0.1, 2.0, 0.0]}),
     r"goals\[2\] = \[0\.1, 2\.0, 0\.0\]: inside an obstacle"),
    ("goal inside the pillar", course_dict(goals={1: [1.0, 1.0, 0.0], 2: [3.0, 2.0, 0.0]}),
     r"goals\[2\] .*inside an obstacle"),
    ("unknown goal in track", course_dict(tracks={1: [1, 2, 9]}), r"tracks\[1\]\[2\] = 9: unknown goal"),
    ("track of one goal", course_dict(tracks={1: [2]}), r"tracks\[1\] = \[2\]; expected at least 2 goal ids"),
    ("goal twice in a row", course_dict(tracks={1: [1, 2, 2, 3]}), r"tracks\[1\]\[2\] = 2: the same goal twice"),
    ("track not a list", course_dict(tracks={1: "1, 2"}), r"tracks\[1\] = '1, 2'; expected a list"),
    ("open polygon", course_dict(map={"segments": room_segments()[:-1].tolist()}),
     r"segments\[\d+\] = .*the outline is open at"),
    ("segments of three numbers", course_dict(map={"segments": [[0, 0, 1], [1, 0, 1], [1, 1, 0]]}),
     r"map\.segments = "),
    ("unknown map field", course_dict(map={"segments": room_segments().tolist(), "scale": 2}),
     r"map\.scale = 2: unknown field"),
]


@pytest.mark.parametrize(("case", "data", "message"), BAD_COURSES, ids=[c[0] for c in BAD_COURSES])
def test_malformed_course_files_name_the_field(tmp_path, case, data, message):
    path = write(tmp_path, data)
    with pytest.raises(CourseError, match=message) as caught:
        load_course(path)
    assert str(path) in str(caught.value)


def test_unreadable_files_are_course_errors(tmp_path):
    with pytest.raises(CourseError, match="file not found"):
        load_course(tmp_path / "absent.yaml")
    with pytest.raises(CourseError, match=r"not valid YAML at line \d+, column \d+"):
        load_course(write(tmp_path, "name: x\ngoals: [1, 2\n"))


def test_save_and_load_round_trip_inline(tmp_path):
    course = load_course(write(tmp_path, course_dict()))
    again = load_course(save_course(course, tmp_path / "again.yaml"))
    assert again.equals(course) and again.description == course.description


@pytest.fixture(scope="module")
def generated():
    return course_from_layout(generate("apartment", 1), name="flat", description="generated flat")


def test_generated_course_is_saved_by_recipe_and_regenerated(tmp_path, generated):
    path = save_course(generated, tmp_path / "flat.yaml")
    data = yaml.safe_load(path.read_text())
    assert data["map"] == {"generator": "apartment", "seed": 1}
    again = load_course(path)
    assert again.equals(generated) and again.segments.tobytes() == generated.segments.tobytes()
    assert set(again.tracks[1]) == set(generated.goals)  # the default track visits every goal


def test_export_round_trip_through_map_server(tmp_path, generated):
    paths = export_course(generated, tmp_path / "out")
    assert {p.name for p in paths.values()} == {"flat.yaml", "flat.pgm", "flat.course.yaml"}
    again = load_course(paths["course"])
    assert again.map_source.kind == "map_server"
    assert yaml.safe_load(paths["course"].read_text())["map"] == {"map_server": "flat.yaml"}
    assert again.grid.equals(generated.grid)
    assert again.goals == generated.goals and again.tracks == generated.tracks and again.labels == generated.labels
    assert segment_set(again.segments) == segment_set(generated.segments)


def test_course_constructor_checks_labels_and_tracks():
    segments = room_segments()
    with pytest.raises(CourseError, match=r"labels\[5\]"):
        Course.from_segments(name="r", segments=segments, goals={1: [1, 1, 0]}, labels={5: "nowhere"})
    with pytest.raises(CourseError, match=r"tracks\[1\]\[1\] = 4"):
        Course.from_segments(name="r", segments=segments, goals={1: [1, 1, 0], 2: [5, 3, 0]}, tracks={1: [1, 4]})
    with pytest.raises(CourseError, match=r"name = ''"):
        Course.from_segments(name="", segments=segments, goals={1: [1, 1, 0]})


def small_course(n_goals: int = 5) -> Course:
    goals = {g: [0.5 + g * 0.8, 1.0, 0.0] for g in range(1, n_goals + 1)}
    return Course.from_segments(name="row", segments=room_segments(), goals=goals)


def test_random_goal_sequence_never_repeats_a_goal_immediately():
    course = small_course()
    seq = course.random_goal_sequence(np.random.default_rng(3), 2000)
    assert all(a != b for a, b in zip(seq[:-1], seq[1:], strict=True))
    counts = collections.Counter(seq)
    assert set(counts) == set(course.goals) and min(counts.values()) > 300  # about 400 each
    assert seq == course.random_goal_sequence(np.random.default_rng(3), 2000)
    assert seq != course.random_goal_sequence(np.random.default_rng(4), 2000)


def test_random_goal_sequence_continues_after_a_goal():
    course = small_course(2)
    assert course.random_goal_sequence(np.random.default_rng(0), 4, after=1) == (2, 1, 2, 1)
    stream = course.iter_random_goals(np.random.default_rng(0), after=2)
    assert [next(stream) for _ in range(4)] == [1, 2, 1, 2]
    with pytest.raises(CourseError, match="after = 7"):
        course.random_goal_sequence(np.random.default_rng(0), 3, after=7)


def test_random_track_visits_every_goal_before_repeating():
    track = random_track([1, 2, 3, 4, 5, 6], np.random.default_rng(1), 14)
    assert sorted(track[:6]) == [1, 2, 3, 4, 5, 6]
    assert all(a != b for a, b in zip(track[:-1], track[1:], strict=True)) and len(track) == 14
