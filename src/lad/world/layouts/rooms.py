"""Rooms, doorways and furniture carved into a :class:`~lad.world.layouts.plan.FloorPlan` (cell units).

Every helper keeps the generators' promise about widths: a doorway is at least the vehicle's passage width,
and furniture either touches a wall (or another obstacle) or leaves at least a passage beside it, so no
free gap narrower than a doorway is ever made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lad.world.layouts.plan import SIDES, Box, FloorPlan, GeneratorParams, Vehicle

_INWARD = {"S": (0, 1), "N": (0, -1), "W": (1, 0), "E": (-1, 0)}  # into a room from its side


# -- rooms and doors ------------------------------------------------------------------------------------
def door_box(room: Box, side: str, centre: int, width: int, thickness: int) -> Box:
    """The opening through the wall on ``side`` of ``room``, ``width`` cells wide, centred at ``centre``.

    ``centre`` is along the side (x for S/N, y for W/E); the box spans the wall's ``thickness``.
    """
    lo = centre - width // 2
    hi = lo + width
    if side == "S":
        return Box(lo, room.y0 - thickness, hi, room.y0)
    if side == "N":
        return Box(lo, room.y1, hi, room.y1 + thickness)
    if side == "W":
        return Box(room.x0 - thickness, lo, room.x0, hi)
    return Box(room.x1, lo, room.x1 + thickness, hi)


def door_centre_range(room: Box, side: str, width: int, margin: int) -> tuple[int, int]:
    """Inclusive range of door centres on ``side`` keeping ``margin`` cells of wall beside the opening."""
    lo, hi = (room.x0, room.x1) if side in ("S", "N") else (room.y0, room.y1)
    a = lo + margin + width // 2
    b = hi - margin - (width - width // 2)
    return (a, b) if a <= b else ((lo + hi) // 2, (lo + hi) // 2)


def _turn_centre(room: Box, side: str, centre: int, vehicle: Vehicle) -> int:
    """Where along ``side`` a vehicle that came through a door at ``centre`` can turn clear of the side walls."""
    lo, hi = (room.x0, room.x1) if side in ("S", "N") else (room.y0, room.y1)
    keep = vehicle.turn_radius + 3
    if hi - lo < 2 * keep:
        return (lo + hi) // 2
    return min(max(centre, lo + keep), hi - keep)


def entry_zone(room: Box, side: str, centre: int, width: int, vehicle: Vehicle) -> Box:
    """Free zone inside ``room`` behind a door: room to drive in and turn around (clipped to the room).

    It spans the doorway (plus a little) and the circle the vehicle sweeps turning at :func:`entry_spot`.
    """
    turn = _turn_centre(room, side, centre, vehicle)
    lo = min(centre - width // 2 - 6, turn - vehicle.turn_radius - 2)
    hi = max(centre + width - width // 2 + 6, turn + vehicle.turn_radius + 2)
    depth = 2 * vehicle.turn_radius + 6
    if side == "S":
        zone = Box(lo, room.y0, hi, room.y0 + depth)
    elif side == "N":
        zone = Box(lo, room.y1 - depth, hi, room.y1)
    elif side == "W":
        zone = Box(room.x0, lo, room.x0 + depth, hi)
    else:
        zone = Box(room.x1 - depth, lo, room.x1, hi)
    return zone.clip(room) or room


def entry_spot(room: Box, side: str, centre: int, vehicle: Vehicle) -> tuple[float, float, float]:
    """A pose [cells, rad] just inside a door, facing into the room, where it can turn around."""
    depth = vehicle.turn_radius + 3
    dx, dy = _INWARD[side]
    along = _turn_centre(room, side, centre, vehicle)
    if side in ("S", "N"):
        x = along
        y = room.y0 + depth if side == "S" else room.y1 - depth
    else:
        y = along
        x = room.x0 + depth if side == "W" else room.x1 - depth
    return float(x), float(y), math.atan2(dy, dx)


def approach_spot(room: Box, side: str, centre: int, thickness: int, vehicle: Vehicle
                  ) -> tuple[float, float, float]:
    """A pose [cells, rad] outside a door, facing it, its front ``standoff`` cells from the wall."""
    dx, dy = _INWARD[side]
    back = thickness + vehicle.front + vehicle.standoff
    if side in ("S", "N"):
        x = centre
        y = room.y0 - back if side == "S" else room.y1 + back
    else:
        y = centre
        x = room.x0 - back if side == "W" else room.x1 + back
    return float(x), float(y), math.atan2(dy, dx)


def split_length(rng: np.random.Generator, length: int, wall: int, min_part: int, max_part: int
                 ) -> list[tuple[int, int]]:
    """Split ``length`` cells into parts of ``min_part..max_part`` cells separated by ``wall`` cells.

    Returns ``(start, end)`` offsets of each part. Parts are as even as the random draw allows; a length
    below ``min_part`` gives one part.
    """
    mean = 0.5 * (min_part + max_part)
    n = max(1, int(round((length + wall) / (mean + wall))))
    while n > 1 and (length - (n - 1) * wall) / n < min_part:
        n -= 1
    weights = rng.uniform(0.8, 1.2, n)
    usable = length - (n - 1) * wall
    sizes = np.floor(usable * weights / weights.sum()).astype(int)
    sizes = np.maximum(sizes, min(min_part, usable // n))
    sizes[-1] = usable - sizes[:-1].sum()
    parts, start = [], 0
    for size in sizes:
        parts.append((start, start + int(size)))
        start += int(size) + wall
    return parts


# -- furniture ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Item:
    """A piece of furniture: ``along`` x ``depth`` cells; wall items stand with their back to a wall."""

    name: str
    along: int  # [cells] size parallel to the wall it stands against (or the x size of a free item)
    depth: int  # [cells] size away from the wall (or the y size of a free item)
    against_wall: bool = True
    goal: bool = True  # propose a goal in front of it


def _clear_of(box: Box, room: Box, others: list[Box], keepouts: list[Box], passage: int) -> bool:
    """Room for a wheelchair around ``box``: every gap to the room's sides and to other boxes is either
    closed (touching) or at least ``passage`` cells; keep-out zones stay untouched."""
    if not box.inside(room):
        return False
    if any(g != 0 and g < passage for g in box.side_gaps(room).values()):
        return False
    if any(box.overlaps(k) for k in keepouts):
        return False
    return all(box.gap(o) >= passage for o in others)


def place_item(rng: np.random.Generator, item: Item, room: Box, others: list[Box], keepouts: list[Box],
               passage: int, *, tries: int = 40, walls: tuple[str, ...] = SIDES) -> tuple[Box, str] | None:
    """Find a random spot for ``item`` in ``room``; returns ``(box, open_side)`` or None.

    Wall items stand against one of ``walls`` (sides of ``room``). ``open_side`` is the side of the box
    facing the room (where someone would stand to use it).
    """
    for _ in range(tries):
        if item.against_wall:
            side = walls[int(rng.integers(len(walls)))]
            along, depth = item.along, item.depth
            if side in ("S", "N"):
                if along > room.w or depth > room.h:
                    continue
                x0 = _snap_choice(rng, room.x0, room.x1 - along, passage)
                y0 = room.y0 if side == "S" else room.y1 - depth
                box = Box(x0, y0, x0 + along, y0 + depth)
            else:
                if along > room.h or depth > room.w:
                    continue
                y0 = _snap_choice(rng, room.y0, room.y1 - along, passage)
                x0 = room.x0 if side == "W" else room.x1 - depth
                box = Box(x0, y0, x0 + depth, y0 + along)
            opposite = {"S": "N", "N": "S", "W": "E", "E": "W"}[side]
            open_side = opposite
        else:
            lo_x, hi_x = room.x0 + passage, room.x1 - passage - item.along
            lo_y, hi_y = room.y0 + passage, room.y1 - passage - item.depth
            if hi_x < lo_x or hi_y < lo_y:
                continue
            x0 = int(rng.integers(lo_x, hi_x + 1))
            y0 = int(rng.integers(lo_y, hi_y + 1))
            box = Box(x0, y0, x0 + item.along, y0 + item.depth)
            gaps = box.side_gaps(room)
            open_side = max(gaps, key=lambda s: (gaps[s], SIDES.index(s)))
        if _clear_of(box, room, others, keepouts, passage):
            return box, open_side
    return None


def _snap_choice(rng: np.random.Generator, lo: int, hi: int, passage: int) -> int:
    """A start in ``[lo, hi]``: flush with either end, or anywhere leaving a passage at both ends."""
    options = [lo, hi]
    if hi - lo >= 2 * passage:
        options.append(int(rng.integers(lo + passage, hi - passage + 1)))
    return options[int(rng.integers(len(options)))]


def facing_spot(box: Box, side: str, vehicle: Vehicle) -> tuple[float, float, float]:
    """A pose [cells, rad] in front of ``box``'s ``side``, facing it, front ``standoff`` cells away."""
    back = vehicle.front + vehicle.standoff
    cx, cy = box.centre
    if side == "S":
        return cx, box.y0 - back, math.pi / 2
    if side == "N":
        return cx, box.y1 + back, -math.pi / 2
    if side == "W":
        return box.x0 - back, cy, 0.0
    return box.x1 + back, cy, math.pi


def furnish(plan: FloorPlan, rng: np.random.Generator, room: Box, items: list[Item], keepouts: list[Box],
            vehicle: Vehicle, room_label: str, *, goal_items: int = 1) -> list[Box]:
    """Place ``items`` in ``room`` (skipping those that do not fit); propose a goal at the first
    ``goal_items`` placed items that want one (``Item.goal``)."""
    placed: list[Box] = []
    n_goals = 0
    for item in items:
        found = place_item(rng, item, room, placed, keepouts, vehicle.passage)
        if found is None:
            continue
        box, side = found
        plan.add_furniture(box)
        placed.append(box)
        if item.goal and n_goals < goal_items:
            x, y, yaw = facing_spot(box, side, vehicle)
            plan.add_spot(x, y, yaw, f"{item.name}, {room_label}")
            n_goals += 1
    return placed


def open_door(plan: FloorPlan, rng: np.random.Generator, room: Box, side: str, p: GeneratorParams, *,
              extra_widths: tuple[float, ...] = (0.0, 0.0, 0.1, 0.2),
              limits: tuple[int, int] | None = None) -> tuple[int, int]:
    """Cut a doorway through the wall on ``side`` of ``room``; returns ``(centre, width)`` [cells].

    The width is the minimum passage plus one of ``extra_widths`` [m]; at least 0.3 m of wall stays on each
    side of the opening, and the opening stays within ``limits`` (cells along the side) when given.
    """
    v = p.vehicle()
    width = v.passage + p.cells(float(extra_widths[int(rng.integers(len(extra_widths)))]))
    margin = p.cells(0.3)
    span = room
    if limits is not None:
        if side in ("S", "N"):
            span = Box(max(room.x0, limits[0]), room.y0, min(room.x1, limits[1]), room.y1)
        else:
            span = Box(room.x0, max(room.y0, limits[0]), room.x1, min(room.y1, limits[1]))
    lo, hi = door_centre_range(span, side, width, margin)
    centre = int(rng.integers(lo, hi + 1))
    plan.carve(door_box(room, side, centre, width, p.cells(p.wall_thickness)))
    return centre, width


def fit_out_room(plan: FloorPlan, rng: np.random.Generator, room: Box, sides: list[str], label: str,
                 items: list[Item], p: GeneratorParams, *, approach_chance: float = 0.2,
                 furniture_goal_chance: float = 0.3, furniture_goals: int = 1,
                 keepouts: tuple[Box, ...] = (), door_limits: tuple[int, int] | None = None) -> list[Box]:
    """Carve ``room`` with a door on each of ``sides``, propose its goals, and furnish it.

    The first door gets a required goal just inside it (facing into the room); each door gets a goal in
    front of it outside with probability ``approach_chance``; with probability ``furniture_goal_chance``,
    the first ``furniture_goals`` pieces of furniture get a goal in front of them. Furniture also stays out
    of ``keepouts`` (e.g. the zone behind an opening made elsewhere). Doors stay within ``door_limits`` (see
    :func:`open_door`). Returns the keep-out zones behind the doors.
    """
    v = p.vehicle()
    t = p.cells(p.wall_thickness)
    plan.carve(room)
    zones = []
    for k, side in enumerate(sides):
        centre, width = open_door(plan, rng, room, side, p, limits=door_limits)
        zones.append(entry_zone(room, side, centre, width, v))
        if k == 0:
            plan.add_spot(*entry_spot(room, side, centre, v), label, required=True)
        if rng.random() < approach_chance:
            plan.add_spot(*approach_spot(room, side, centre, t, v), f"door of {label}")
    goal_items = rng.random() < furniture_goal_chance
    furnish(plan, rng, room, items, zones + list(keepouts), v, label,
            goal_items=furniture_goals if goal_items else 0)
    return zones
