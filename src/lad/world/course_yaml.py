"""Course files: YAML in, :class:`~lad.world.course.Course` out, and back.

Format (every field but ``description`` and ``tracks`` is required)::

    name: train-corridor
    description: Offices and store rooms off two corridors
    map:                          # exactly one of the three forms
      generator: corridor_rooms   #   a procedural layout: generator, seed, and parameters
      seed: 3                     #   that differ from the generator's defaults
      width: 20.0
    # map: {map_server: maps/lab.yaml}             a ROS map_server map, relative to this file; optional
    #                                              simplify: TOL [m] (at most one cell) for fewer segments
    #                                              whose obstacles only grow (no gap through a wall)
    # map: {segments: [[0, 0, 4, 0], ...], resolution: 0.05}   closed outlines written inline [m]
    goals:                        # id -> [x, y, yaw] [m, m, rad], or {pose: [x, y, yaw], label: text}
      1: {pose: [2.5, 3.0, 1.5708], label: office 3}
      2: [8.0, 3.0, 0.0]
    # goals: [{id: 1, pose: [2.5, 3.0, 1.5708], label: office 3}, ...]   the same as a list
    tracks:                       # id -> ordered goal ids (at least 2, no goal twice in a row)
      1: [1, 2, 1]

A bare map_server YAML file (``image``, ``resolution``, ``origin``, ... as SLAM writes it) loads too, as a course
of that map without goals (:func:`course_from_map`).

Generated geometry is regenerated on load (deterministic for the seed); a map_server map is loaded as is and
its outlines traced from it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lad.core.errors import CourseError
from lad.world.course import DEFAULT_RESOLUTION, Course, MapSource
from lad.world.grid import OccupancyGrid
from lad.world.outline import check_closed, simplify_outlines, trace_outlines

TOP_FIELDS = ("name", "description", "map", "goals", "tracks")
REQUIRED_FIELDS = ("name", "map", "goals")
MAP_FORMS = ("generator", "map_server", "segments")


def load_course(path, *, footprint=None) -> Course:
    """Read a course YAML file (see the module docstring for the format).

    Args:
        path: the course file.
        footprint: optional wheelchair outline ``(M, 2)`` [m]; when given, every goal is also checked to be
            reachable for it (:func:`lad.world.reachability.check_goals_reachable`).

    Raises:
        CourseError: the file is missing, not YAML, or malformed; the message names the file and the field.
        UnreachableGoalError: a goal is unreachable for ``footprint``.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CourseError(path, "", problem="file not found", expected="an existing course YAML file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise CourseError(path, "", problem=f"cannot be read ({error})", expected="a UTF-8 YAML file") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise CourseError(path, "", problem=f"not valid YAML{where}: {getattr(error, 'problem', error)}",
                          expected="a YAML mapping") from None
    if isinstance(data, Mapping) and "image" in data and "map" not in data:
        course = course_from_map(path)
    else:
        course = course_from_dict(data, source=str(path), base_dir=path.parent)
    if footprint is not None:
        from lad.world.reachability import check_goals_reachable

        check_goals_reachable(course, footprint)
    return course


def course_from_map(map_path) -> Course:
    """A bare map_server map (``MAP.yaml`` + its image, as SLAM writes them) as a course without goals or tracks,
    named after the file; ``lad world goals`` places goals on it.

    Raises:
        MapError: the map is malformed (as :func:`lad.world.mapserver.load_map`).
    """
    from lad.world.mapserver import load_map

    map_path = Path(map_path).resolve()
    grid = load_map(map_path)
    segments = trace_outlines(grid)
    check_closed(segments, map_path)
    return Course(name=map_path.stem, description=f"the map_server map {map_path.name}, without goals",
                  segments=segments, grid=grid, goals={},
                  map_source=MapSource(map_server=map_path, resolution=grid.resolution), source=str(map_path))


def course_from_dict(data: Any, *, source: str = "<dict>", base_dir: Path | None = None) -> Course:
    """Build a course from the parsed YAML mapping ``data``; relative map paths resolve against ``base_dir``."""
    if not isinstance(data, Mapping):
        raise CourseError(source, "", type(data).__name__, "a YAML mapping with fields " + ", ".join(TOP_FIELDS),
                          "the file is not a mapping")
    for key in data:
        if key not in TOP_FIELDS:
            raise CourseError(source, str(key), data[key], "one of the fields " + ", ".join(TOP_FIELDS),
                              "unknown field")
    for key in REQUIRED_FIELDS:
        if key not in data or data[key] is None:
            raise CourseError(source, key, expected=_EXPECTED[key])
    segments, grid, map_source = _read_map(data["map"], source, base_dir or Path("."))
    goals, labels = _read_goals(data["goals"], source)
    if not goals:
        raise CourseError(source, "goals", {}, "at least one goal (lad world goals places some on a map)")
    tracks = _read_tracks(data.get("tracks") or {}, source)
    name = data["name"]
    if not isinstance(name, str):
        raise CourseError(source, "name", name, "a string")
    return Course(name=name, description=str(data.get("description") or "").strip(), segments=segments,
                  grid=grid, goals=goals, labels=labels, tracks=tracks, map_source=map_source, source=source)


_EXPECTED = {
    "name": "a short name for the course, e.g. train-corridor",
    "map": "a mapping: {generator: KIND, seed: S, ...}, {map_server: file.yaml} or {segments: [...]}",
    "goals": "a mapping of goal id -> [x, y, yaw], or a list of {id, pose, label}",
}


def _read_map(spec: Any, source: str, base_dir: Path) -> tuple[np.ndarray, OccupancyGrid, MapSource]:
    if not isinstance(spec, Mapping):
        raise CourseError(source, "map", spec, _EXPECTED["map"])
    forms = [k for k in MAP_FORMS if k in spec]
    if len(forms) != 1:
        raise CourseError(source, "map", dict(spec), "exactly one of " + ", ".join(MAP_FORMS),
                          "no map form given" if not forms else "several map forms given")
    form = forms[0]
    if form == "generator":
        from lad.world.generator import generate

        params = {k: v for k, v in spec.items() if k not in ("generator", "seed")}
        if "seed" not in spec:
            raise CourseError(source, "map.seed", expected="a non-negative integer seed for the generator")
        layout = generate(spec["generator"], spec["seed"], source=source, **params)
        return layout.segments, layout.grid, MapSource(generator=layout.kind, seed=layout.seed, params=params,
                                                       resolution=layout.grid.resolution)
    if form == "map_server":
        from lad.world.mapserver import load_map

        _only(spec, ("map_server", "simplify"), source)
        value = spec["map_server"]
        if not isinstance(value, str) or not value:
            raise CourseError(source, "map.map_server", value, "the path of a map_server YAML file")
        map_path = (base_dir / value).resolve()
        if not map_path.is_file():
            raise CourseError(source, "map.map_server", value, "an existing map_server YAML file",
                              f"{map_path} not found")
        grid = load_map(map_path)
        tolerance = spec.get("simplify", 0.0)
        if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) \
                or not 0.0 <= tolerance <= grid.resolution * (1 + 1e-9):
            raise CourseError(source, "map.simplify", tolerance,
                              f"a tolerance in metres from 0 (the exact outline) to one cell, {grid.resolution:g}")
        segments = trace_outlines(grid)
        if tolerance > 0:
            segments = simplify_outlines(segments, float(tolerance))
        check_closed(segments, map_path)
        return segments, grid, MapSource(map_server=map_path, resolution=grid.resolution,
                                         simplify=float(tolerance))
    _only(spec, ("segments", "resolution"), source)
    resolution = spec.get("resolution", DEFAULT_RESOLUTION)
    if isinstance(resolution, bool) or not isinstance(resolution, (int, float)) or not resolution > 0:
        raise CourseError(source, "map.resolution", resolution, "a positive cell size in metres")
    rows = spec["segments"]
    try:
        segments = np.asarray(rows, dtype=np.float64)
    except (TypeError, ValueError):
        raise CourseError(source, "map.segments", rows, "a list of [x0, y0, x1, y1] in metres") from None
    if segments.ndim != 2 or segments.shape[1] != 4 or len(segments) < 3:
        raise CourseError(source, "map.segments", rows, "a list of at least 3 [x0, y0, x1, y1] in metres")
    check_closed(segments, source)
    grid = OccupancyGrid.from_segments(segments, float(resolution))
    return segments, grid, MapSource(inline=True, resolution=float(resolution))


def _only(spec: Mapping, allowed: tuple[str, ...], source: str) -> None:
    for key in spec:
        if key not in allowed:
            raise CourseError(source, f"map.{key}", spec[key], "only " + ", ".join(allowed) + " in this map form",
                              "unknown field")


def _goal_id(key: Any, source: str, where: str) -> int:
    if isinstance(key, str) and key.strip().isdigit():
        key = int(key)
    if isinstance(key, bool) or not isinstance(key, int) or key < 1:
        raise CourseError(source, where, key, "a goal id: an integer >= 1")
    return key


def _read_goals(spec: Any, source: str) -> tuple[dict[int, Any], dict[int, str]]:
    entries: list[tuple[int, Any, str]] = []
    if isinstance(spec, Mapping):
        for key, value in spec.items():
            gid = _goal_id(key, source, f"goals[{key!r}]")
            entries.append((gid, *_pose_and_label(value, source, f"goals[{gid}]")))
    elif isinstance(spec, list):
        for k, item in enumerate(spec):
            if not isinstance(item, Mapping) or "id" not in item or "pose" not in item:
                raise CourseError(source, f"goals[{k}]", item, "a mapping {id: N, pose: [x, y, yaw], label: text}")
            gid = _goal_id(item["id"], source, f"goals[{k}].id")
            if any(gid == e[0] for e in entries):
                raise CourseError(source, f"goals[{k}].id", gid, "ids used once", "duplicate goal id")
            entries.append((gid, *_pose_and_label(item, source, f"goals[{gid}]", listed=True)))
    else:
        raise CourseError(source, "goals", spec, _EXPECTED["goals"])
    if not entries:
        raise CourseError(source, "goals", spec, "at least one goal")
    goals = {gid: pose for gid, pose, _ in entries}
    labels = {gid: label for gid, _, label in entries if label}
    return goals, labels


def _pose_and_label(value: Any, source: str, where: str, *, listed: bool = False) -> tuple[Any, str]:
    if isinstance(value, Mapping):
        allowed = ("id", "pose", "label") if listed else ("pose", "label")
        for key in value:
            if key not in allowed:
                raise CourseError(source, f"{where}.{key}", value[key], "only " + ", ".join(allowed), "unknown field")
        if "pose" not in value:
            raise CourseError(source, f"{where}.pose", expected="[x, y, yaw] in metres and radians")
        label = value.get("label") or ""
        if not isinstance(label, (str, int, float)):
            raise CourseError(source, f"{where}.label", label, "a short text")
        return value["pose"], str(label)
    return value, ""


def _read_tracks(spec: Any, source: str) -> dict[int, Any]:
    if isinstance(spec, list):
        spec = {k + 1: v for k, v in enumerate(spec)}
    if not isinstance(spec, Mapping):
        raise CourseError(source, "tracks", spec, "a mapping of track id -> list of goal ids")
    out = {}
    for key, value in spec.items():
        tid = _goal_id(key, source, f"tracks[{key!r}]")
        if not isinstance(value, list):
            raise CourseError(source, f"tracks[{tid}]", value, "a list of goal ids, e.g. [1, 4, 2]")
        out[tid] = value
    return out


# -- writing --------------------------------------------------------------------------------------------
class _Flow(list):
    """A list written on one line."""


class _FlowMap(dict):
    """A mapping written on one line."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(_Flow, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True))
_Dumper.add_representer(_FlowMap, lambda d, v: d.represent_mapping("tag:yaml.org,2002:map", v, flow_style=True))


def course_to_dict(course: Course, *, map_path: Path | None = None, base_dir: Path | None = None) -> dict:
    """The YAML mapping of ``course``; ``map_path`` (a map_server YAML) replaces its map source."""
    base_dir = base_dir or Path(".")
    src = course.map_source
    if map_path is not None or src.kind == "map_server":
        target = Path(map_path if map_path is not None else src.map_server).resolve()
        map_spec: dict[str, Any] = {"map_server": os.path.relpath(target, base_dir.resolve())}
        if src.kind == "map_server" and src.simplify > 0:
            map_spec["simplify"] = float(src.simplify)
    elif src.kind == "generator":
        map_spec = {"generator": src.generator, "seed": int(src.seed), **dict(src.params)}
    else:
        map_spec = {"segments": [_Flow(float(v) for v in row) for row in course.segments],
                    "resolution": float(course.grid.resolution)}
    goals = {}
    for gid in course.goal_ids:
        pose = _Flow([float(course.goals[gid].x), float(course.goals[gid].y), float(course.goals[gid].yaw)])
        goals[gid] = _FlowMap(pose=pose, label=course.labels[gid]) if gid in course.labels else pose
    out: dict[str, Any] = {"name": course.name}
    if course.description:
        out["description"] = course.description
    out["map"] = map_spec
    out["goals"] = goals
    if course.tracks:
        out["tracks"] = {tid: _Flow(track) for tid, track in course.tracks.items()}
    return out


def save_course(course: Course, path, *, map_path=None) -> Path:
    """Write ``course`` as a course YAML file; returns its path.

    Args:
        course: the course.
        path: the file to write (its directory must exist).
        map_path: a map_server YAML file to reference instead of the course's own map source (written
            relative to ``path``); courses built in memory without one are written with inline segments.
    """
    path = Path(path)
    data = course_to_dict(course, map_path=None if map_path is None else Path(map_path), base_dir=path.parent)
    header = f"# lad course {course.name!r}: map, goals [x, y, yaw] in metres and radians, and tracks.\n"
    path.write_text(header + yaml.dump(data, Dumper=_Dumper, sort_keys=False, allow_unicode=True, width=110),
                    encoding="utf-8")
    return path
