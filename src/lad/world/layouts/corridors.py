"""Corridor buildings: ``corridor_rooms`` (corridors with side rooms) and ``hallway_loop`` (a ring)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lad.core.errors import ConfigError
from lad.world.layouts.plan import Box, FloorPlan, GeneratorParams
from lad.world.layouts.rooms import Item, fit_out_room, place_item, split_length


def _m(p: GeneratorParams, *sizes: float) -> list[int]:
    return [p.cells(s) for s in sizes]


# Furniture by kind of room: (name, along [m], depth [m], against a wall).
ROOM_KINDS: dict[str, list[tuple[str, float, float, bool]]] = {
    "office": [("desk", 1.4, 0.7, True), ("cabinet", 0.9, 0.45, True), ("table", 1.2, 0.8, False),
               ("bookshelf", 1.2, 0.35, True)],
    "meeting room": [("meeting table", 2.0, 1.0, False), ("sideboard", 1.6, 0.45, True)],
    "store room": [("shelf", 2.0, 0.5, True), ("shelf", 1.6, 0.5, True), ("crate", 0.8, 0.8, True)],
    "lab": [("bench", 2.4, 0.7, True), ("cupboard", 1.0, 0.6, True), ("trolley", 0.9, 0.6, False)],
    "waiting room": [("sofa", 1.8, 0.8, True), ("coffee table", 1.0, 0.6, False)],
}


def room_items(p: GeneratorParams, kind: str, rng: np.random.Generator, max_items: int) -> list[Item]:
    """Up to ``max_items`` (at least one) pieces of furniture for a room of ``kind``, in random order."""
    catalogue = ROOM_KINDS[kind]
    order = rng.permutation(len(catalogue))
    n = int(rng.integers(1, max(1, max_items) + 1)) if max_items > 0 else 0
    return [Item(name, p.cells(a), p.cells(d), wall) for name, a, d, wall in (catalogue[i] for i in order[:n])]


def _mirror(plan: FloorPlan, rng: np.random.Generator) -> FloorPlan:
    return plan.mirrored(horizontal=bool(rng.random() < 0.5), vertical=bool(rng.random() < 0.5))


# -- corridor_rooms -------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class CorridorRoomsParams(GeneratorParams):
    """Two long corridors joined by a third at one end; rooms above, between and below them.

    The default 20 x 20 m plan is the scene the simulator's benchmarks are quoted in (about 200 segments).
    """

    corridor_width: float = 2.0  # [m] narrowest corridor; each is drawn up to 0.4 m wider
    min_room_width: float = 3.2  # [m]
    max_room_width: float = 5.2  # [m]
    max_furniture: int = 2  # pieces per room (at least one is placed when > 0)
    through_room_chance: float = 0.35  # rooms between the corridors open onto both

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.corridor_width < 2 * self.vehicle_front + 0.2:
            raise ConfigError(type(self).__name__, "corridor_width", self.corridor_width,
                              f">= {2 * self.vehicle_front + 0.2:.2f} m so the vehicle can turn in it")
        if self.max_room_width < self.min_room_width:
            raise ConfigError(type(self).__name__, "max_room_width", self.max_room_width,
                              f">= min_room_width = {self.min_room_width}")
        needed = 2 * self.outer_wall_thickness + 2 * (self.corridor_width + 0.4) + 3 * 3.0 + 4 * self.wall_thickness
        if self.height < needed:
            raise ConfigError(type(self).__name__, "height", self.height, f">= {needed:.2f} m")
        if self.width < self.corridor_width + self.min_room_width + 2 * self.outer_wall_thickness + 0.2:
            raise ConfigError(type(self).__name__, "width", self.width, "room for a corridor and one room")
        if not 0.0 <= self.through_room_chance <= 1.0:
            raise ConfigError(type(self).__name__, "through_room_chance", self.through_room_chance, "in [0, 1]")


def draw_corridor_rooms(p: CorridorRoomsParams, rng: np.random.Generator) -> FloorPlan:
    """Draw one plan (see :class:`CorridorRoomsParams`)."""
    v = p.vehicle()
    T, t, W, H = _m(p, p.outer_wall_thickness, p.wall_thickness, p.width, p.height)
    plan = FloorPlan(W, H, p.resolution)
    cw = [p.cells(p.corridor_width) + int(rng.integers(0, p.cells(0.4) + 1)) for _ in range(3)]
    avail = H - 2 * T - cw[0] - cw[1] - 4 * t
    weights = rng.uniform(0.85, 1.15, 3)
    depths = np.floor(avail * weights / weights.sum()).astype(int)
    depths[2] = avail - depths[0] - depths[1]
    ya = T + int(depths[0]) + t
    yb = ya + cw[0] + t + int(depths[1]) + t
    corridor_a, corridor_b = Box(T, ya, W - T, ya + cw[0]), Box(T, yb, W - T, yb + cw[1])
    for box in (corridor_a, corridor_b, Box(T, ya, T + cw[2], yb + cw[1])):
        plan.carve(box)
    bands = [(Box(T, T, W - T, ya - t), ["N"]),
             (Box(T + cw[2] + t, ya + cw[0] + t, W - T, yb - t), ["S", "N"]),
             (Box(T, yb + cw[1] + t, W - T, H - T), ["S"])]
    kinds = list(ROOM_KINDS)
    number = 0
    for band, sides in bands:
        for a, b in split_length(rng, band.w, t, p.cells(p.min_room_width), p.cells(p.max_room_width)):
            number += 1
            room = Box(band.x0 + a, band.y0, band.x0 + b, band.y1)
            if len(sides) == 2:
                doors = list(sides) if rng.random() < p.through_room_chance else [sides[int(rng.integers(2))]]
            else:
                doors = list(sides)
            kind = kinds[int(rng.integers(len(kinds)))]
            fit_out_room(plan, rng, room, doors, f"{kind} {number}", room_items(p, kind, rng, p.max_furniture), p)
    # Dead ends of the two corridors, facing the end wall; and the corner where the cross corridor meets them.
    back = v.front + v.standoff
    for name, box in (("A", corridor_a), ("B", corridor_b)):
        plan.add_spot(box.x1 - back, box.centre[1], 0.0, f"end of corridor {name}")
    plan.add_spot(T + cw[2] / 2, ya + cw[0] / 2, math.pi / 2, "foot of the cross corridor")
    return _mirror(plan, rng)


# -- hallway_loop ---------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class HallwayLoopParams(GeneratorParams):
    """A rectangular loop of hallways around a block of rooms, with rooms outside the loop on some sides."""

    hallway_width: float = 1.9  # [m] narrowest hallway; each side is drawn up to 0.6 m wider
    outer_room_depth: float = 3.6  # [m] rooms outside the loop (each side varies by +-0.4 m)
    min_room_width: float = 3.2  # [m]
    max_room_width: float = 5.0  # [m]
    max_furniture: int = 2
    benches: int = 3  # benches along the hallways (each leaves at least a wide hallway beside it)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.hallway_width < 2 * self.vehicle_front + 0.2:
            raise ConfigError(type(self).__name__, "hallway_width", self.hallway_width,
                              f">= {2 * self.vehicle_front + 0.2:.2f} m so the vehicle can turn in it")
        for name in ("width", "height"):
            needed = (2 * (self.outer_wall_thickness + self.outer_room_depth + 0.4 + self.hallway_width + 0.6
                           + self.wall_thickness) + self.min_room_width + 2 * self.wall_thickness)
            if getattr(self, name) < needed:
                raise ConfigError(type(self).__name__, name, getattr(self, name), f">= {needed:.2f} m")


def draw_hallway_loop(p: HallwayLoopParams, rng: np.random.Generator) -> FloorPlan:
    """Draw one plan (see :class:`HallwayLoopParams`)."""
    T, t, W, H = _m(p, p.outer_wall_thickness, p.wall_thickness, p.width, p.height)
    plan = FloorPlan(W, H, p.resolution)
    sides = ["S", "E", "N", "W"]
    with_rooms = [s for s in sides if rng.random() < 0.75]
    while len(with_rooms) < 2:
        extra = sides[int(rng.integers(4))]
        if extra not in with_rooms:
            with_rooms.append(extra)
    depth = {s: (p.cells(p.outer_room_depth) + int(rng.integers(-p.cells(0.4), p.cells(0.4) + 1)) + t
                 if s in with_rooms else 0) for s in sides}
    hw = {s: p.cells(p.hallway_width) + int(rng.integers(0, p.cells(0.6) + 1)) for s in sides}
    ring = Box(T + depth["W"], T + depth["S"], W - T - depth["E"], H - T - depth["N"])
    block = Box(ring.x0 + hw["W"], ring.y0 + hw["S"], ring.x1 - hw["E"], ring.y1 - hw["N"])
    plan.carve(ring)
    plan.fill(block)
    kinds = list(ROOM_KINDS)
    number = 0
    zones: list[Box] = []

    def room(box: Box, door_sides: list[str], limits: tuple[int, int] | None = None) -> None:
        nonlocal number
        number += 1
        kind = kinds[int(rng.integers(len(kinds)))]
        zones.extend(fit_out_room(plan, rng, box, door_sides, f"{kind} {number}",
                                  room_items(p, kind, rng, p.max_furniture), p, approach_chance=0.0,
                                  door_limits=limits))

    # Rooms inside the loop: two rows, each room opening onto the hallway beside it.
    inner = block.expand(-t)
    mid = inner.y0 + (inner.h - t) // 2
    rows = [(Box(inner.x0, inner.y0, inner.x1, mid), "S"), (Box(inner.x0, mid + t, inner.x1, inner.y1), "N")]
    for band, side in rows:
        for a, b in split_length(rng, band.w, t, p.cells(p.min_room_width), p.cells(p.max_room_width)):
            room(Box(band.x0 + a, band.y0, band.x0 + b, band.y1), [side])
    # Rooms outside the loop, opening inwards. Rooms beyond the south and north hallways are laid out along
    # the loop, the end ones stretched into the corners, so that every door opens onto the hallway.
    for s in sides:
        if s not in with_rooms:
            continue
        if s in ("S", "N"):
            y0, y1 = (T, ring.y0 - t) if s == "S" else (ring.y1 + t, H - T)
            parts = split_length(rng, ring.w, t, p.cells(p.min_room_width), p.cells(p.max_room_width))
            for k, (a, b) in enumerate(parts):
                x0 = T if k == 0 else ring.x0 + a
                x1 = W - T if k == len(parts) - 1 else ring.x0 + b
                room(Box(x0, y0, x1, y1), ["N" if s == "S" else "S"], (ring.x0, ring.x1))
        else:
            x0, x1 = (T, ring.x0 - t) if s == "W" else (ring.x1 + t, W - T)
            for a, b in split_length(rng, ring.h, t, p.cells(p.min_room_width), p.cells(p.max_room_width)):
                room(Box(x0, ring.y0 + a, x1, ring.y0 + b), ["E" if s == "W" else "W"])
    # Corners of the loop, facing anticlockwise along it.
    for (cx, cy), yaw, name in (((ring.x0 + hw["W"] / 2, ring.y0 + hw["S"] / 2), 0.0, "south-west"),
                                ((ring.x1 - hw["E"] / 2, ring.y0 + hw["S"] / 2), math.pi / 2, "south-east"),
                                ((ring.x1 - hw["E"] / 2, ring.y1 - hw["N"] / 2), math.pi, "north-east"),
                                ((ring.x0 + hw["W"] / 2, ring.y1 - hw["N"] / 2), -math.pi / 2, "north-west")):
        plan.add_spot(cx, cy, yaw, f"{name} corner")
    _add_benches(plan, rng, p, ring, block, hw, zones)
    return _mirror(plan, rng)


def _add_benches(plan: FloorPlan, rng: np.random.Generator, p: HallwayLoopParams, ring: Box, block: Box,
                 hw: dict[str, int], zones: list[Box]) -> None:
    """Benches against the loop's outer wall, clear of doorways, leaving a hallway wide enough to turn."""
    v = p.vehicle()
    bench = Item("bench", p.cells(1.5), p.cells(0.45), True)
    keep_clear = 2 * v.turn_radius + 4  # [cells] hallway left beside a bench
    strips = {"S": Box(ring.x0, ring.y0, ring.x1, block.y0), "N": Box(ring.x0, block.y1, ring.x1, ring.y1),
              "W": Box(ring.x0, block.y0, block.x0, block.y1), "E": Box(block.x1, block.y0, ring.x1, block.y1)}
    # Doorways on either side of a hallway must stay clear, and so must the corners.
    door_fronts = [z.expand(v.turn_radius + 4) for z in zones]
    corners = [Box(ring.x0, ring.y0, block.x0, block.y0), Box(block.x1, ring.y0, ring.x1, block.y0),
               Box(block.x1, block.y1, ring.x1, ring.y1), Box(ring.x0, block.y1, block.x0, ring.y1)]
    placed: list[Box] = []
    for _ in range(p.benches):
        candidates = [s for s in strips if hw[s] - bench.depth >= keep_clear]
        if not candidates:
            return
        side = candidates[int(rng.integers(len(candidates)))]
        strip = strips[side]
        # Only the outer side of the strip is a wall; the block side faces open hallway.
        found = place_item(rng, bench, strip, placed, door_fronts + [c.expand(v.passage) for c in corners],
                           v.passage, walls=(side,))
        if found is not None:
            plan.add_furniture(found[0])
            placed.append(found[0])
