"""Courses: a map, numbered goals and tracks (finite goal lists), as in the thesis' obstacle courses.

A :class:`Course` holds the exact obstacle outlines (``segments``, the single source of truth that lidar and
collision use), the occupancy grid derived from them, goals numbered from 1, and tracks. Courses are stored
as YAML (see :mod:`lad.world.course_yaml` for the format, :func:`load_course` and :func:`save_course`).

Data collection in the thesis drives to randomly chosen goal numbers without end
(:meth:`Course.random_goal_sequence`); evaluation drives the fixed tracks.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lad.core.errors import CourseError, InputError
from lad.core.types import Pose2D
from lad.world.grid import FREE, OccupancyGrid
from lad.world.outline import check_closed

DEFAULT_RESOLUTION = 0.05  # [m / cell] of grids derived from segments


@dataclass(frozen=True, kw_only=True)
class MapSource:
    """Where a course's geometry comes from: exactly one of a generator, a map_server file or inline segments.

    Attributes:
        generator: generator name (``lad.world.generator.GENERATORS``), with ``seed`` and ``params``.
        seed: the generator's seed.
        params: generator parameters that differ from its defaults.
        map_server: path of a map_server YAML file (absolute once loaded).
        inline: True when the segments are written in the course file itself.
        resolution: [m / cell] of the grid derived from generated or inline segments.
        simplify: [m] tolerance the map_server map's traced outlines were simplified with
            (:func:`lad.world.outline.simplify_outlines`); 0 for the exact outline.
    """

    generator: str | None = None
    seed: int | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    map_server: Path | None = None
    inline: bool = False
    resolution: float = DEFAULT_RESOLUTION
    simplify: float = 0.0

    @property
    def kind(self) -> str:
        """``"generator"``, ``"map_server"``, ``"inline"`` or ``"none"`` (built in memory)."""
        if self.generator is not None:
            return "generator"
        if self.map_server is not None:
            return "map_server"
        return "inline" if self.inline else "none"


@dataclass(frozen=True, kw_only=True, eq=False)
class Course:
    """A map with numbered goals and tracks.

    Attributes:
        name: short identifier (e.g. ``train-corridor``).
        description: one line for people.
        segments: ``(N, 4)`` [m] closed obstacle outlines, obstacle on the left; read-only.
        grid: the occupancy grid of the course (rasterised from ``segments``, or the loaded map_server map).
        goals: goal id (>= 1) -> pose in the map frame; none for a bare map (``lad world goals`` places some).
        labels: goal id -> short label (``"kitchen"``); goals without one are absent.
        tracks: track id (>= 1) -> ordered goal ids (at least 2, no goal twice in a row).
        map_source: where the geometry came from (for saving and reports).
        source: the course file, or a description of where the course was built; quoted in errors.
    """

    name: str
    description: str = ""
    segments: np.ndarray
    grid: OccupancyGrid
    goals: dict[int, Pose2D]
    labels: dict[int, str] = field(default_factory=dict)
    tracks: dict[int, tuple[int, ...]] = field(default_factory=dict)
    map_source: MapSource = field(default_factory=MapSource)
    source: str = "<memory>"

    def __post_init__(self) -> None:
        src = self.source
        if not isinstance(self.name, str) or not self.name.strip():
            raise CourseError(src, "name", self.name, "a non-empty string")
        if not isinstance(self.description, str):
            raise CourseError(src, "description", self.description, "a string")
        check_closed(self.segments, src)
        segments = np.array(self.segments, dtype=np.float64).reshape(-1, 4)
        segments.setflags(write=False)
        object.__setattr__(self, "segments", segments)
        if not isinstance(self.grid, OccupancyGrid):
            raise CourseError(src, "grid", type(self.grid).__name__, "an OccupancyGrid")
        object.__setattr__(self, "goals", _checked_goals(self.goals, self.grid, src))
        labels = {int(k): str(v) for k, v in dict(self.labels).items()}
        for gid in labels:
            if gid not in self.goals:
                raise CourseError(src, f"labels[{gid}]", labels[gid], f"a label of one of the goals {_ids(self.goals)}")
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "tracks", _checked_tracks(self.tracks, self.goals, src))

    # -- derived ----------------------------------------------------------------------------------------
    @property
    def source_name(self) -> str:
        """What errors quote: the course file, or the course's name when it was built in memory."""
        return self.source if self.source != "<memory>" else f"course {self.name!r}"

    @property
    def goal_ids(self) -> tuple[int, ...]:
        """Goal ids in increasing order."""
        return tuple(sorted(self.goals))

    def checked_track(self, track) -> tuple[int, ...]:
        """``track`` (goal ids) as a tuple of ints, checked as a lap's track.

        Raises:
            InputError: a goal id the course lacks, or fewer than two goals.
        """
        track = tuple(int(g) for g in track)
        for g in track:
            if g not in self.goals:
                raise InputError(self.name, "track", g, f"goal ids of the course: {sorted(self.goals)}")
        if len(track) < 2:
            raise InputError(self.name, "track", track, "at least two goals")
        return track

    def goal_array(self) -> np.ndarray:
        """Goal poses ``(G, 3)`` ``[x, y, yaw]`` in the order of :attr:`goal_ids`."""
        return np.array([self.goals[g].as_array() for g in self.goal_ids]).reshape(-1, 3)

    def label(self, goal_id: int) -> str:
        """The goal's label, or ``"goal N"``."""
        return self.labels.get(goal_id, f"goal {goal_id}")

    def leg_lengths(self, track_id: int) -> np.ndarray:
        """Straight-line distances [m] between consecutive goals of a track, ``(len(track) - 1,)``."""
        track = self.tracks[track_id]
        xy = np.array([[self.goals[g].x, self.goals[g].y] for g in track])
        return np.hypot(*np.diff(xy, axis=0).T)

    # -- goal sequences ---------------------------------------------------------------------------------
    def random_goal_sequence(self, rng: np.random.Generator, length: int, *, after: int | None = None
                             ) -> tuple[int, ...]:
        """``length`` random goal ids, each drawn uniformly from the goals other than the previous one.

        This is the thesis' data collection: "continuously drive to randomly selected goal numbers". Pass
        the last goal of a previous call as ``after`` to continue the same endless sequence.

        Args:
            rng: the source of randomness (same state, same sequence).
            length: number of goals to draw (>= 0).
            after: the goal driven to just before the sequence, which cannot come first.
        """
        if int(length) != length or length < 0:
            raise CourseError(self.source_name, "length", length, "a non-negative integer")
        ids = np.array(self.goal_ids, dtype=np.int64)
        if len(ids) < 2:
            raise CourseError(self.source_name, "goals", len(ids), "at least 2 goals for a random sequence")
        if after is not None and after not in self.goals:
            raise CourseError(self.source_name, "after", after, f"one of the goal ids {_ids(self.goals)}")
        out = []
        previous = after
        for _ in range(int(length)):
            if previous is None:
                choice = int(ids[rng.integers(len(ids))])
            else:
                # Draw among the others: index into the ids with the previous one removed.
                k = int(rng.integers(len(ids) - 1))
                others = ids[ids != previous]
                choice = int(others[k])
            out.append(choice)
            previous = choice
        return tuple(out)

    def iter_random_goals(self, rng: np.random.Generator, *, after: int | None = None) -> Iterator[int]:
        """An endless stream of random goal ids with no immediate repeats (see :meth:`random_goal_sequence`)."""
        previous = after
        while True:
            (previous,) = self.random_goal_sequence(rng, 1, after=previous)
            yield previous

    # -- construction -----------------------------------------------------------------------------------
    @classmethod
    def from_segments(cls, *, name: str, segments, goals: Mapping[int, Any], resolution: float = DEFAULT_RESOLUTION,
                      **kwargs) -> Course:
        """Build a course from outlines ``(N, 4)`` [m], deriving its grid at ``resolution`` [m / cell].

        ``goals`` may hold :class:`Pose2D` or ``[x, y, yaw]``; other keyword arguments go to the constructor.
        """
        source = kwargs.get("source", "<memory>")
        check_closed(segments, source)
        grid = OccupancyGrid.from_segments(np.asarray(segments, dtype=np.float64), resolution)
        kwargs.setdefault("map_source", MapSource(inline=True, resolution=resolution))
        return cls(name=name, segments=segments, grid=grid, goals=dict(goals), **kwargs)

    def equals(self, other: Course) -> bool:
        """Same grid, goals (to 1e-9), labels, tracks and segments (as a set of rows)."""
        return (self.grid.equals(other.grid) and self.goal_ids == other.goal_ids
                and all(np.allclose(self.goals[g].as_array(), other.goals[g].as_array(), atol=1e-9)
                        for g in self.goals)
                and self.labels == other.labels and self.tracks == other.tracks
                and segment_set(self.segments) == segment_set(other.segments))


def segment_set(segments: np.ndarray, decimals: int = 9) -> set[tuple[float, ...]]:
    """The segments as a set of rounded ``(x0, y0, x1, y1)`` tuples (order-free comparison)."""
    return {tuple(row) for row in np.round(np.asarray(segments, dtype=np.float64), decimals).tolist()}


def _ids(goals: Mapping[int, Any]) -> str:
    ids = sorted(goals)
    if len(ids) > 12:
        return f"{ids[0]}..{ids[-1]}"
    return str(ids)


def _checked_goals(goals: Mapping[int, Any], grid: OccupancyGrid, src: str) -> dict[int, Pose2D]:
    if not isinstance(goals, Mapping):
        raise CourseError(src, "goals", goals, "a mapping of goal id -> [x, y, yaw]")
    out: dict[int, Pose2D] = {}  # (none: a bare map, see lad.world.course_yaml.course_from_map)
    (xmin, ymin), = grid.grid_to_map([[0.0, 0.0]])
    xmax, ymax = xmin + grid.size_m[0], ymin + grid.size_m[1]
    for key, value in goals.items():
        if isinstance(key, bool) or not isinstance(key, (int, np.integer)) or key < 1:
            raise CourseError(src, f"goals[{key!r}]", key, "goal ids that are integers >= 1")
        gid = int(key)
        pose = as_pose(value, src, f"goals[{gid}].pose")
        rows, cols, inside = grid.cell_of([[pose.x, pose.y]])
        if not inside[0]:
            raise CourseError(src, f"goals[{gid}]", _show(pose),
                              f"a position inside the map, x in [{xmin:g}, {xmax:g}] and y in [{ymin:g}, {ymax:g}] m",
                              "outside the map")
        if grid.occupancy[rows[0], cols[0]] != FREE:
            raise CourseError(src, f"goals[{gid}]", _show(pose), "a position on a free cell of the map",
                              "inside an obstacle (or an unknown cell)")
        out[gid] = pose
    return dict(sorted(out.items()))


def _checked_tracks(tracks: Mapping[int, Any], goals: Mapping[int, Pose2D], src: str) -> dict[int, tuple[int, ...]]:
    if not isinstance(tracks, Mapping):
        raise CourseError(src, "tracks", tracks, "a mapping of track id -> list of goal ids")
    out: dict[int, tuple[int, ...]] = {}
    for key, value in tracks.items():
        if isinstance(key, bool) or not isinstance(key, (int, np.integer)) or key < 1:
            raise CourseError(src, f"tracks[{key!r}]", key, "track ids that are integers >= 1")
        tid = int(key)
        if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
            raise CourseError(src, f"tracks[{tid}]", value, "a list of goal ids")
        seq = list(value)
        if len(seq) < 2:
            raise CourseError(src, f"tracks[{tid}]", seq, "at least 2 goal ids")
        for k, gid in enumerate(seq):
            if isinstance(gid, bool) or not isinstance(gid, (int, np.integer)) or int(gid) not in goals:
                raise CourseError(src, f"tracks[{tid}][{k}]", gid, f"one of the goal ids {_ids(goals)}",
                                  "unknown goal")
            if k > 0 and int(gid) == int(seq[k - 1]):
                raise CourseError(src, f"tracks[{tid}][{k}]", gid, "a goal different from the one before it",
                                  "the same goal twice in a row")
        out[tid] = tuple(int(g) for g in seq)
    return dict(sorted(out.items()))


def as_pose(value: Any, src: str, field_name: str) -> Pose2D:
    """A :class:`Pose2D` from a Pose2D or 3 finite numbers ``[x, y, yaw]``; CourseError otherwise."""
    if isinstance(value, Pose2D):
        return value
    expected = "[x, y, yaw]: 3 finite numbers in metres and radians"
    if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__len__") or len(value) != 3:
        raise CourseError(src, field_name, value, expected)
    numbers = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
            raise CourseError(src, field_name, list(value), expected)
        numbers.append(float(v))
    return Pose2D(*numbers)


def _show(pose: Pose2D) -> list[float]:
    return [round(pose.x, 4), round(pose.y, 4), round(pose.yaw, 4)]


def random_track(goal_ids, rng: np.random.Generator, length: int | None = None) -> tuple[int, ...]:
    """A track visiting the goals in random order: every goal once, then random goals (no immediate repeats)
    until ``length`` goals (default: one visit of each)."""
    ids = np.array(sorted(goal_ids), dtype=np.int64)
    order = [int(g) for g in rng.permutation(ids)]
    length = len(order) if length is None else int(length)
    track = order[:length]
    while len(track) < length:
        others = ids[ids != track[-1]]
        track.append(int(others[rng.integers(len(others))]))
    return tuple(track)


def course_from_layout(layout, *, name: str, description: str = "",
                       tracks: Mapping[int, Any] | None = None, source: str = "<memory>") -> Course:
    """A course from a generated :class:`~lad.world.generator.Layout`, keeping its goals and labels.

    Without ``tracks``, one track visits every goal once in an order drawn from the layout's seed.
    """
    if tracks is None:
        tracks = {1: random_track(layout.goals, np.random.default_rng([layout.seed, 1]))}
    map_source = MapSource(generator=layout.kind, seed=layout.seed, params=layout.overrides(),
                           resolution=layout.grid.resolution)
    return Course(name=name, description=description, segments=layout.segments, grid=layout.grid,
                  goals=dict(layout.goals), labels=dict(layout.labels), tracks=dict(tracks),
                  map_source=map_source, source=source)


def load_course(path, *, footprint=None) -> Course:
    """Read a course YAML file; see :func:`lad.world.course_yaml.load_course`.

    Example:
        >>> course = load_course("my_course.yaml")  # doctest: +SKIP
        >>> course.tracks[1]  # doctest: +SKIP
        (1, 4, 2, 7)
    """
    from lad.world.course_yaml import load_course as _load

    return _load(path, footprint=footprint)


def save_course(course: Course, path, *, map_path=None) -> Path:
    """Write a course YAML file; see :func:`lad.world.course_yaml.save_course`."""
    from lad.world.course_yaml import save_course as _save

    return _save(course, path, map_path=map_path)


def export_course(course: Course, directory, name: str | None = None) -> dict[str, Path]:
    """Write ``course`` as a ROS map_server map plus a course file that references it.

    Writes ``DIR/NAME.yaml`` and ``DIR/NAME.pgm`` (the map) and ``DIR/NAME.course.yaml``. Loading the course
    file back gives the same grid, goals and tracks, and outlines equal to the course's as a set. A bare map
    (no goals) is written as the map alone.

    Returns:
        ``{"map": ..., "image": ..., "course": ...}`` paths (no ``"course"`` for a bare map).
    """
    from lad.world.mapserver import save_map

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    name = name or course.name
    map_yaml = save_map(course.grid, directory / f"{name}.yaml")
    if not course.goals:
        return {"map": map_yaml, "image": directory / f"{name}.pgm"}
    course_path = save_course(course, directory / f"{name}.course.yaml", map_path=map_yaml)
    return {"map": map_yaml, "image": directory / f"{name}.pgm", "course": course_path}
