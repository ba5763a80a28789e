"""Procedural floor plans in whole grid cells, so the traced outline is exact.

A :class:`FloorPlan` starts solid and has free space carved out of it (rooms, corridors, doorways), then
furniture filled back in. Every coordinate is an integer number of cells of ``resolution`` metres, so the
obstacle cells *are* the geometry: tracing them gives the exact wall and furniture outlines.

:class:`Box` is an axis-aligned, half-open cell rectangle ``[x0, x1) x [y0, y1)``. Sides are named by compass
direction in the map frame: ``"S"`` (-y), ``"N"`` (+y), ``"W"`` (-x), ``"E"`` (+x).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields

import numpy as np

from lad.core.errors import ConfigError
from lad.core.kinematics import wrap_angle

SIDES = ("S", "E", "N", "W")
_COMPASS = re.compile(r"\b(north|south|east|west)\b")


def mirror_label(label: str, *, horizontal: bool, vertical: bool) -> str:
    """Swap compass words in ``label`` the way a left-right / bottom-top flip moves them."""
    swap = {}
    if horizontal:
        swap.update(east="west", west="east")
    if vertical:
        swap.update(north="south", south="north")
    return _COMPASS.sub(lambda m: swap.get(m.group(1), m.group(1)), label)


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle of cells ``[x0, x1) x [y0, y1)`` (integers, cell units)."""

    x0: int
    y0: int
    x1: int
    y1: int

    def __post_init__(self) -> None:
        if self.x1 <= self.x0 or self.y1 <= self.y0:
            raise ValueError(f"empty box {self}")

    @property
    def w(self) -> int:
        """Width [cells]."""
        return self.x1 - self.x0

    @property
    def h(self) -> int:
        """Height [cells]."""
        return self.y1 - self.y0

    @property
    def centre(self) -> tuple[float, float]:
        """Centre [cells]."""
        return 0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1)

    def expand(self, n: int) -> Box:
        """Grown by ``n`` cells on every side (shrunk for negative ``n``)."""
        return Box(self.x0 - n, self.y0 - n, self.x1 + n, self.y1 + n)

    def clip(self, other: Box) -> Box | None:
        """The intersection with ``other``, or None when they do not overlap."""
        x0, y0 = max(self.x0, other.x0), max(self.y0, other.y0)
        x1, y1 = min(self.x1, other.x1), min(self.y1, other.y1)
        return Box(x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None

    def overlaps(self, other: Box) -> bool:
        """True when the interiors intersect."""
        return self.clip(other) is not None

    def gap(self, other: Box) -> int:
        """Separation [cells] along the most separating axis; <= 0 when they touch or overlap."""
        return max(other.x0 - self.x1, self.x0 - other.x1, other.y0 - self.y1, self.y0 - other.y1)

    def inside(self, other: Box) -> bool:
        """True when this box lies within ``other``."""
        return self.x0 >= other.x0 and self.y0 >= other.y0 and self.x1 <= other.x1 and self.y1 <= other.y1

    def side_gaps(self, room: Box) -> dict[str, int]:
        """Distance [cells] from each side of this box to the same side of an enclosing ``room``."""
        return {"S": self.y0 - room.y0, "N": room.y1 - self.y1, "W": self.x0 - room.x0, "E": room.x1 - self.x1}


@dataclass(frozen=True)
class GoalSpot:
    """A candidate goal: a pose [cells, rad] with a label; required spots must survive verification."""

    x: float  # [cells]
    y: float  # [cells]
    yaw: float  # [rad]
    label: str
    required: bool = False


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """The envelope a generator plans for, in cells: widths of passages and where goals may stand."""

    half_width: int  # [cells] half the vehicle width, rounded up
    front: int  # [cells] base_link to the front edge
    rear: int  # [cells] base_link to the rear edge
    passage: int  # [cells] minimum doorway / passage width (vehicle width + door margin, rounded up)
    standoff: int  # [cells] gap kept between the vehicle's front and what it stops in front of

    @property
    def turn_radius(self) -> int:
        """[cells] radius of the circle the footprint sweeps when turning in place about base_link."""
        return int(math.ceil(math.hypot(max(self.front, self.rear), self.half_width)))


@dataclass
class FloorPlan:
    """A solid block of ``height x width`` cells from which free space is carved (mutable builder)."""

    width: int  # [cells]
    height: int  # [cells]
    resolution: float  # [m / cell]
    solid: np.ndarray = field(init=False)  # (H, W) bool, True = obstacle
    spots: list[GoalSpot] = field(default_factory=list)
    furniture: list[Box] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.solid = np.ones((self.height, self.width), dtype=bool)

    @property
    def bounds(self) -> Box:
        """The whole plan."""
        return Box(0, 0, self.width, self.height)

    def carve(self, box: Box) -> None:
        """Make ``box`` free (rooms, corridors, doorways)."""
        self.solid[box.y0:box.y1, box.x0:box.x1] = False

    def fill(self, box: Box) -> None:
        """Make ``box`` solid (furniture, pillars)."""
        self.solid[box.y0:box.y1, box.x0:box.x1] = True

    def add_furniture(self, box: Box) -> None:
        """Fill ``box`` and remember it as furniture."""
        self.fill(box)
        self.furniture.append(box)

    def is_free(self, box: Box) -> bool:
        """True when every cell of ``box`` is free (and inside the plan)."""
        if not box.inside(self.bounds):
            return False
        return not self.solid[box.y0:box.y1, box.x0:box.x1].any()

    def add_spot(self, x: float, y: float, yaw: float, label: str, *, required: bool = False) -> None:
        """Propose a goal at ``(x, y)`` [cells] with heading ``yaw`` [rad]."""
        self.spots.append(GoalSpot(float(x), float(y), float(yaw), label, required))

    def mirrored(self, *, horizontal: bool, vertical: bool) -> FloorPlan:
        """A copy flipped left-right and/or bottom-top, spots included (their labels' compass words too);
        furniture boxes are dropped."""
        out = FloorPlan(self.width, self.height, self.resolution)
        solid = self.solid
        if horizontal:
            solid = solid[:, ::-1]
        if vertical:
            solid = solid[::-1, :]
        out.solid = solid.copy()
        for s in self.spots:
            x, y, yaw = s.x, s.y, s.yaw
            if horizontal:
                x, yaw = self.width - x, math.pi - yaw
            if vertical:
                y, yaw = self.height - y, -yaw
            yaw = wrap_angle(yaw)
            label = mirror_label(s.label, horizontal=horizontal, vertical=vertical)
            out.spots.append(GoalSpot(x, y, yaw, label, s.required))
        return out


@dataclass(frozen=True, kw_only=True)
class GeneratorParams:
    """Parameters every generator shares; each generator extends them with its own.

    Sizes are in metres and snapped to whole cells of ``resolution``. Doorways and passages are at least
    ``vehicle_width + door_margin`` wide (rounded up to a cell). The vehicle envelope (``vehicle_*``) is what
    goals are placed and verified for while generating, so a layout depends only on its parameters and seed;
    the default envelope is a little larger than the ARTA wheelchair.
    """

    width: float = 20.0  # [m] outer size along x, outer walls included
    height: float = 20.0  # [m] outer size along y
    wall_thickness: float = 0.10  # [m] interior walls
    outer_wall_thickness: float = 0.15  # [m]
    vehicle_width: float = 0.70  # [m]
    vehicle_front: float = 0.80  # [m] base_link to the front edge
    vehicle_rear: float = 0.40  # [m] base_link to the rear edge
    door_margin: float = 0.25  # [m] added to vehicle_width for the narrowest doorway or passage
    min_goals: int = 8
    resolution: float = 0.05  # [m / cell]

    def __post_init__(self) -> None:
        owner = f"{type(self).__name__}"
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type in ("int", int):
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                    raise ConfigError(owner, f.name, value, "a non-negative integer")
            elif f.type in ("float", float):
                if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
                        or not math.isfinite(value) or value <= 0:
                    raise ConfigError(owner, f.name, value, "a positive number")
        if self.min_goals < 2:
            raise ConfigError(owner, "min_goals", self.min_goals, "at least 2")
        for name in ("width", "height", "wall_thickness", "outer_wall_thickness"):
            value = getattr(self, name)
            if abs(value / self.resolution - round(value / self.resolution)) > 1e-6:
                raise ConfigError(owner, name, value, f"a multiple of the resolution {self.resolution} m")

    def cells(self, metres: float) -> int:
        """``metres`` rounded to whole cells."""
        return int(round(metres / self.resolution))

    def cells_up(self, metres: float) -> int:
        """``metres`` rounded up to whole cells (for minimum widths)."""
        return int(math.ceil(metres / self.resolution - 1e-9))

    @property
    def passage(self) -> float:
        """[m] the narrowest doorway or passage, rounded up to a cell."""
        return round(self.cells_up(self.vehicle_width + self.door_margin) * self.resolution, 9)

    def vehicle(self) -> Vehicle:
        """The vehicle envelope in cells."""
        return Vehicle(half_width=self.cells_up(0.5 * self.vehicle_width), front=self.cells_up(self.vehicle_front),
                       rear=self.cells_up(self.vehicle_rear),
                       passage=self.cells_up(self.vehicle_width + self.door_margin), standoff=self.cells(0.3))

    def footprint(self) -> np.ndarray:
        """The vehicle envelope as a counter-clockwise rectangle ``(4, 2)`` [m] in base_link."""
        hw = 0.5 * self.vehicle_width
        return np.array([[-self.vehicle_rear, -hw], [self.vehicle_front, -hw], [self.vehicle_front, hw],
                         [-self.vehicle_rear, hw]], dtype=np.float64)
