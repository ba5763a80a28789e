"""Procedural generators of abstract indoor environments, deterministic for a seed (thesis §5.1, fig. 5.2).

Each generator draws a floor plan in whole grid cells (walls as solid rectangles, doorways and passages at
least ``vehicle_width + door_margin`` wide), proposes goals where a person would drive to, and hands back a
:class:`Layout`: the exact outline segments traced from the plan, the grid they rasterise to, and the goals
that survived verification.

Verification uses the vehicle envelope in the parameters (see
:class:`~lad.world.layouts.plan.GeneratorParams`): candidate goals that are in collision or cannot be reached
from the others are dropped; if a required goal (one inside every room) is lost, or fewer than ``min_goals``
remain, the generator draws the plan again from the same random stream. The layout is therefore a pure
function of ``(kind, seed, params)``. Passing ``footprint`` additionally checks the final goals for that
wheelchair and raises if one is unreachable.

Example:
    >>> layout = generate("corridor_rooms", seed=3)  # doctest: +SKIP
    >>> len(layout.segments), len(layout.goals)  # doctest: +SKIP
    (196, 21)
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lad.core.errors import ConfigError, CourseError
from lad.core.registry import Registry
from lad.core.types import Pose2D
from lad.world.grid import OccupancyGrid
from lad.world.layouts import apartment, clutter, corridors, office
from lad.world.layouts.plan import FloorPlan, GeneratorParams
from lad.world.outline import trace_outlines
from lad.world.reachability import ConfigurationSpace, check_goals_reachable

MAX_ATTEMPTS = 12
_FEATURE_NUMBER = re.compile(r"\s+\d+(-\d+)?\b")
_MIN_GOAL_SPACING = 1.5  # [m] a candidate this close to an earlier goal is a duplicate


@dataclass(frozen=True)
class GeneratorKind:
    """A registered generator: its parameter dataclass and the function that draws a plan."""

    name: str
    params_type: type[GeneratorParams]
    draw: Callable[[Any, np.random.Generator], FloorPlan]
    summary: str

    def param_names(self) -> list[str]:
        """Names of the parameters this generator accepts."""
        return [f.name for f in dataclasses.fields(self.params_type)]


GENERATORS: Registry[GeneratorKind] = Registry("course generator")
for _kind in (
    GeneratorKind("corridor_rooms", corridors.CorridorRoomsParams, corridors.draw_corridor_rooms,
                  "two corridors joined by a third, with furnished side rooms behind doorways"),
    GeneratorKind("open_office", office.OpenOfficeParams, office.draw_open_office,
                  "an open-plan office with desk islands and cabinets, and meeting rooms along one side"),
    GeneratorKind("hallway_loop", corridors.HallwayLoopParams, corridors.draw_hallway_loop,
                  "a loop of hallways around a block of rooms, with rooms outside the loop"),
    GeneratorKind("cluttered_room", clutter.ClutteredRoomParams, clutter.draw_cluttered_room,
                  "one large room full of boxes and shelves, with passages exactly as narrow as allowed"),
    GeneratorKind("apartment", apartment.ApartmentParams, apartment.draw_apartment,
                  "a flat: hall, living room, kitchen, bedroom, bathroom and study connected by doors"),
):
    GENERATORS.register(_kind.name, _kind)


@dataclass(frozen=True, kw_only=True, eq=False)
class Layout:
    """A generated environment: exact geometry, its grid, and verified goals."""

    kind: str
    seed: int
    params: GeneratorParams
    segments: np.ndarray  # (N, 4) [m] closed outlines, obstacle on the left
    grid: OccupancyGrid  # rasterised from ``segments``
    goals: dict[int, Pose2D]  # numbered from 1
    labels: dict[int, str]
    attempts: int  # plans drawn until one passed verification

    def overrides(self) -> dict[str, Any]:
        """The parameters that differ from the generator's defaults (what a course file needs to say)."""
        defaults = type(self.params)()
        return {f.name: getattr(self.params, f.name) for f in dataclasses.fields(self.params)
                if getattr(self.params, f.name) != getattr(defaults, f.name)}


def make_params(kind: str, params: Mapping[str, Any] | None = None, source: Any = "generator",
                field_prefix: str = "map") -> GeneratorParams:
    """Build and validate the parameter dataclass of generator ``kind``.

    Raises:
        CourseError: unknown generator (listing the known ones), unknown parameter (listing the valid ones),
            or an invalid value; the field is ``{field_prefix}.<name>``.
    """
    if kind not in GENERATORS:
        raise CourseError(source, f"{field_prefix}.generator", kind, "one of: " + ", ".join(GENERATORS.names()))
    entry = GENERATORS.get(kind)
    params = dict(params or {})
    valid = entry.param_names()
    for name in params:
        if name not in valid:
            raise CourseError(source, f"{field_prefix}.{name}", params[name],
                              f"a parameter of {kind}: " + ", ".join(valid), "unknown parameter")
    try:
        return entry.params_type(**params)
    except ConfigError as error:
        raise CourseError(source, f"{field_prefix}.{error.field}", error.value, error.expected,
                          error.problem) from None


def generate(kind: str, seed: int, *, footprint=None, source: Any = None, **params) -> Layout:
    """Generate a layout of ``kind`` for ``seed`` (same arguments, same layout, bit for bit).

    Args:
        kind: a registered generator name (``GENERATORS.names()``).
        seed: a non-negative integer.
        footprint: optional wheelchair outline ``(M, 2)`` [m] in base_link; when given, the final goals are
            checked for it too.
        source: quoted in errors (e.g. the course file).
        **params: generator parameters (see its params dataclass), e.g. ``width=20.0``.

    Raises:
        CourseError: bad kind, seed or parameter; or no valid layout within ``MAX_ATTEMPTS`` draws.
        UnreachableGoalError: a goal is unreachable for ``footprint``.
    """
    source = source if source is not None else f"generator {kind}"
    p = make_params(kind, params, source)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise CourseError(source, "map.seed", seed, "a non-negative integer")
    entry = GENERATORS.get(kind)
    rng = np.random.default_rng(int(seed))
    problem = ""
    for attempt in range(1, MAX_ATTEMPTS + 1):
        plan = entry.draw(p, rng)
        result = _finish(plan, p)
        if isinstance(result, str):
            problem = result
            continue
        segments, grid, goals, labels = result
        layout = Layout(kind=kind, seed=int(seed), params=p, segments=segments, grid=grid, goals=goals,
                        labels=labels, attempts=attempt)
        if footprint is not None:
            check_goals_reachable(grid, footprint, goals, source)
        return layout
    raise CourseError(source, "map", {"generator": kind, "seed": int(seed)},
                      "parameters that leave room for the vehicle (e.g. a larger size or narrower vehicle)",
                      f"no valid layout in {MAX_ATTEMPTS} attempts; last problem: {problem}")


def _finish(plan: FloorPlan, p: GeneratorParams):
    """Trace and verify a plan: ``(segments, grid, goals, labels)``, or a string saying what failed."""
    res = plan.resolution
    drawn = OccupancyGrid(np.where(plan.solid, 100, 0).astype(np.int8), res)
    segments = trace_outlines(drawn)
    grid = OccupancyGrid.from_segments(segments, res, bounds=(0.0, 0.0, plan.width * res, plan.height * res))
    if not grid.equals(drawn):  # the promise that makes segments the single source of truth
        raise AssertionError("traced outline does not rasterise back to the drawn plan")
    space = ConfigurationSpace.build(grid, p.footprint())
    # Goal coordinates are multiples of half a cell; rounding keeps course files readable.
    poses = [Pose2D(round(s.x * res, 6), round(s.y * res, 6), round(s.yaw, 6)) for s in plan.spots]
    # A goal must leave room to turn in place: the driver arrives, then heads for the next goal.
    components = [0 if space.sweep_collides(q.x, q.y, q.yaw, q.yaw + 2 * math.pi) else space.component_of(q)
                  for q in poses]
    required = [c for c, s in zip(components, plan.spots, strict=True) if s.required]
    counted = [c for c in (required or components) if c]
    if not counted:
        return "no goal candidate is reachable"
    main = max(set(counted), key=lambda c: (counted.count(c), -counted.index(c)))
    for c, s in zip(components, plan.spots, strict=True):
        if s.required and c != main:
            return f"goal {s.label!r} is unreachable"
    goals: dict[int, Pose2D] = {}
    labels: dict[int, str] = {}
    for c, s, q in zip(components, plan.spots, poses, strict=True):
        if c != main:
            continue
        if not s.required and any(math.hypot(q.x - g.x, q.y - g.y) < _MIN_GOAL_SPACING for g in goals.values()):
            continue
        gid = len(goals) + 1
        goals[gid] = q
        # The layouts number their features internally; beside a numbered goal, that number only confuses.
        labels[gid] = _FEATURE_NUMBER.sub("", s.label)
    if len(goals) < p.min_goals:
        return f"only {len(goals)} reachable goals (min_goals={p.min_goals})"
    return segments, grid, goals, labels
