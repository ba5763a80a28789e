"""The built-in catalogue: roles, sizes, tracks, reachability for ARTA, and files in step with recipes."""

from __future__ import annotations

import pytest

from lad.core.errors import NotFoundError
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import (
    RECIPES,
    build_course,
    course_names,
    get_course,
    list_courses,
    role_of,
)
from lad.world.course import save_course
from lad.world.reachability import check_goals_reachable


@pytest.fixture(scope="module")
def courses():
    return {name: get_course(name) for name in course_names()}


def test_roles_split_training_validation_and_test():
    roles = {e.name: e.role for e in list_courses()}
    assert sum(r == "train" for r in roles.values()) >= 3
    assert [e.name for e in list_courses("validation")] == ["validation"]
    assert [e.name for e in list_courses("test")] == ["test"]
    assert role_of("train-office") == "train"
    with pytest.raises(NotFoundError, match="unknown course role 'holdout'"):
        list_courses("holdout")


def test_courses_are_physically_different_environments():
    entries = list_courses()
    assert len({e.generator for e in entries}) == len(entries)
    assert {e.generator for e in list_courses("test")}.isdisjoint(e.generator for e in list_courses("train"))


def test_every_course_has_goals_and_tracks(courses):
    for name, course in courses.items():
        assert len(course.goals) >= 8, name
        assert len(course.tracks) >= 1, name
        assert all(course.label(g) for g in course.goals)
        for tid in course.tracks:
            assert 5.0 <= course.leg_lengths(tid).mean() <= 30.0, (name, tid)


def test_test_course_has_two_tracks_of_ten_goals(courses):
    test = courses["test"]
    assert len(test.tracks) >= 2
    assert [len(track) for track in test.tracks.values()][:2] == [10, 10]


@pytest.mark.parametrize("name", course_names())
def test_every_course_is_reachable_for_arta(courses, name):
    check_goals_reachable(courses[name], get_spec("arta").footprint)


def test_courses_are_cached_and_entries_match_them(courses):
    assert get_course("test") is courses["test"]
    for entry in list_courses():
        course = courses[entry.name]
        assert (entry.n_goals, entry.n_tracks) == (len(course.goals), len(course.tracks))
        assert entry.size_m == course.grid.size_m


@pytest.mark.parametrize("recipe", RECIPES, ids=[r.name for r in RECIPES])
def test_catalogue_files_match_their_recipes(courses, recipe):
    """Fails when a generator changed: rerun `python -m lad.world.catalogue` and review the pictures."""
    assert build_course(recipe).equals(courses[recipe.name])


def test_get_course_accepts_a_path_and_explains_unknown_names(tmp_path, courses):
    path = save_course(courses["train-apartment"], tmp_path / "mine.yaml")
    assert get_course(path).equals(courses["train-apartment"])
    assert get_course(str(path)).name == "train-apartment"
    with pytest.raises(NotFoundError, match="unknown course 'atlantis'; known: train-corridor"):
        get_course("atlantis")
