"""The built-in courses, physically different environments split by role as in the thesis (§4.2, §5.2).

=============== ========== ============== =================================================
name            role       generator      environment
=============== ========== ============== =================================================
train-corridor  train      corridor_rooms corridors with offices, labs and store rooms
train-office    train      open_office    open-plan office with desk islands and side rooms
train-apartment train      apartment      flat: hall, living room, kitchen, bedrooms, bath
validation      validation hallway_loop   a loop of hallways around a block of rooms
test            test       cluttered_room a room of boxes and shelves with narrow aisles
=============== ========== ============== =================================================

Models train on the ``train`` courses, stop early on the ``validation`` course and are scored on the unseen
``test`` course, whose two tracks of 10 goals mirror the thesis' test laps. Each course is a YAML file in
``lad/world/catalogue/`` (the generator's seed and parameters, the goals and the tracks); the geometry is
regenerated when a course is first used and cached for the life of the process.

Example:
    >>> [entry.name for entry in list_courses(role="train")]
    ['train-corridor', 'train-office', 'train-apartment']
    >>> get_course("test").tracks[1]  # doctest: +SKIP
    (3, 11, 7, ...)
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lad.core.errors import NotFoundError
from lad.world.course import Course, course_from_layout, load_course, random_track, save_course

CATALOGUE_DIR = Path(__file__).with_name("catalogue")
ROLES = ("train", "validation", "test")


@dataclass(frozen=True, kw_only=True)
class Recipe:
    """How a built-in course file was made: a generated layout and the lengths of its tracks.

    ``track_lengths`` gives one entry per track: a number of goals, or None for every goal once.
    """

    name: str
    role: str
    generator: str
    seed: int
    description: str
    track_lengths: tuple[int | None, ...] = (None, 10)
    params: dict[str, Any] = field(default_factory=dict)


RECIPES: tuple[Recipe, ...] = (
    Recipe(name="train-corridor", role="train", generator="corridor_rooms", seed=0,
           description="Offices, labs, meeting and store rooms off two corridors joined by a third (20 x 20 m)"),
    Recipe(name="train-office", role="train", generator="open_office", seed=0,
           description="Open-plan office: desk islands, cabinets and a row of side rooms (20 x 20 m)"),
    Recipe(name="train-apartment", role="train", generator="apartment", seed=0,
           description="A flat: hall, living room, kitchen, bedrooms, bathroom and study (16 x 12 m)"),
    Recipe(name="validation", role="validation", generator="hallway_loop", seed=0,
           description="A loop of hallways around a block of rooms, more rooms outside it (20 x 20 m)"),
    Recipe(name="test", role="test", generator="cluttered_room", seed=2, track_lengths=(10, 10),
           description="A room cluttered with crates, shelving and tables; aisles down to the minimum width "
                       "(20 x 20 m)"),
)


@dataclass(frozen=True, kw_only=True)
class CatalogueEntry:
    """A built-in course as listed, without generating it."""

    name: str
    role: str  # train / validation / test
    path: Path  # the course YAML file
    description: str
    generator: str
    seed: int
    params: dict[str, Any]  # generator parameters that differ from the defaults
    n_goals: int
    n_tracks: int

    @property
    def size_m(self) -> tuple[float, float]:
        """``(width, height)`` [m] of the generated map."""
        from lad.world.generator import make_params

        p = make_params(self.generator, self.params, self.path)
        return float(p.width), float(p.height)


def _entry(recipe: Recipe) -> CatalogueEntry:
    path = CATALOGUE_DIR / f"{recipe.name}.yaml"
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    spec = dict(data["map"])
    return CatalogueEntry(name=recipe.name, role=recipe.role, path=path, description=data.get("description", ""),
                          generator=spec.pop("generator"), seed=int(spec.pop("seed")), params=spec,
                          n_goals=len(data["goals"]), n_tracks=len(data.get("tracks") or {}))


def course_names() -> list[str]:
    """Names of the built-in courses, in catalogue order."""
    return [r.name for r in RECIPES]


def list_courses(role: str | None = None) -> list[CatalogueEntry]:
    """The built-in courses (optionally only those with ``role``: train, validation or test)."""
    if role is not None and role not in ROLES:
        raise NotFoundError(f"unknown course role {role!r}; known: {', '.join(ROLES)}")
    return [_entry(r) for r in RECIPES if role is None or r.role == role]


def get_course(name: str | Path) -> Course:
    """A built-in course by name (generated once, then cached), or a course YAML file by path.

    Raises:
        NotFoundError: ``name`` is neither a built-in course nor an existing file.
        CourseError: the file is malformed.
    """
    text = str(name)
    if text in course_names():
        return _builtin(text)
    path = Path(text)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return load_course(path)
    raise NotFoundError(f"unknown course {text!r}; known: {', '.join(course_names())}, or a course YAML file")


def role_of(name: str) -> str:
    """The role (train, validation or test) of a built-in course."""
    for r in RECIPES:
        if r.name == name:
            return r.role
    raise NotFoundError(f"unknown course {name!r}; known: {', '.join(course_names())}")


def courses_with_role(role: str) -> list[Course]:
    """The built-in courses with ``role``, generated (and cached)."""
    return [get_course(e.name) for e in list_courses(role)]


@cache
def _builtin(name: str) -> Course:
    return load_course(CATALOGUE_DIR / f"{name}.yaml")


def build_course(recipe: Recipe) -> Course:
    """Make a course from its recipe: generate the layout and draw its tracks (deterministic).

    Each track is the candidate, among 200 random orders, whose shortest leg is longest, so that laps cross
    the course instead of hopping between neighbouring goals.
    """
    from lad.world.generator import generate

    layout = generate(recipe.generator, recipe.seed, **recipe.params)
    rng = np.random.default_rng([recipe.seed, 2024])
    xy = np.array([[g.x, g.y] for g in layout.goals.values()])
    index = {gid: k for k, gid in enumerate(layout.goals)}
    tracks = {}
    for tid, length in enumerate(recipe.track_lengths, start=1):
        best, best_score = None, -1.0
        for _ in range(200):
            track = random_track(layout.goals, rng, length)
            legs = np.diff(xy[[index[g] for g in track]], axis=0)
            score = float(np.hypot(legs[:, 0], legs[:, 1]).min())
            if score > best_score:
                best, best_score = track, score
        tracks[tid] = best
    course = course_from_layout(layout, name=recipe.name, description=recipe.description, tracks=tracks)
    return dataclasses.replace(course, map_source=dataclasses.replace(course.map_source, params=dict(recipe.params)))


def write_catalogue(directory: Path = CATALOGUE_DIR) -> list[Path]:
    """(Re)write every built-in course file from :data:`RECIPES` into ``directory``; returns the paths.

    Run ``python -m lad.world.catalogue`` after changing a generator, then review the pictures.
    """
    directory.mkdir(parents=True, exist_ok=True)
    return [save_course(build_course(r), directory / f"{r.name}.yaml") for r in RECIPES]


if __name__ == "__main__":
    for written in write_catalogue():
        print(written)
