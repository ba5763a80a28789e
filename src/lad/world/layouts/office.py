"""``open_office``: an open-plan floor of desk islands, with enclosed rooms along one side."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lad.core.errors import ConfigError
from lad.world.layouts.plan import Box, FloorPlan, GeneratorParams
from lad.world.layouts.rooms import Item, facing_spot, fit_out_room, place_item, split_length

SIDE_ROOMS = {
    "meeting room": [("meeting table", 2.2, 1.1, False), ("sideboard", 1.6, 0.45, True)],
    "kitchenette": [("counter", 2.4, 0.6, True), ("fridge", 0.7, 0.7, True), ("bistro table", 0.8, 0.8, False)],
    "copy room": [("printer", 1.0, 0.7, True), ("paper shelf", 1.6, 0.45, True)],
    "manager's office": [("desk", 1.6, 0.8, True), ("cabinet", 1.0, 0.45, True)],
}
# Things that stand in the open area instead of a desk island: (name, x size [m], y size [m]).
OPEN_FEATURES = [("lounge sofas", 2.2, 0.9), ("standing table", 1.2, 1.2), ("plant trough", 1.8, 0.5),
                 ("project table", 2.4, 1.2)]


@dataclass(frozen=True, kw_only=True)
class OpenOfficeParams(GeneratorParams):
    """An open space with a grid of desk islands between aisles, cabinets along the walls, and enclosed
    side rooms along one wall."""

    side_room_depth: float = 4.0  # [m]
    aisle_width: float = 2.0  # [m] narrowest aisle between islands (room to turn beside a desk)
    max_aisle_width: float = 2.6  # [m]
    wall_aisle: float = 2.4  # [m] strip along the open area's walls, cabinets included
    desks_per_island: int = 2  # along x; islands are two desks deep
    island_chance: float = 0.75  # slots holding a desk island (the rest hold a feature or stay empty)

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        if self.aisle_width < self.passage:
            raise ConfigError(owner, "aisle_width", self.aisle_width, f">= the passage width {self.passage:.2f} m")
        if self.max_aisle_width < self.aisle_width:
            raise ConfigError(owner, "max_aisle_width", self.max_aisle_width, f">= aisle_width = {self.aisle_width}")
        if self.desks_per_island < 1:
            raise ConfigError(owner, "desks_per_island", self.desks_per_island, "at least 1")
        needed = 0.7 + self.passage  # the deepest wall item, and a passage beside it
        if self.wall_aisle < needed:
            raise ConfigError(owner, "wall_aisle", self.wall_aisle, f">= {needed:.2f} m")
        if min(self.width, self.height) < 12.0:
            raise ConfigError(owner, "width" if self.width < self.height else "height",
                              min(self.width, self.height), ">= 12 m")


def _sizes_along(rng: np.random.Generator, length: int, item: int, aisle_lo: int, aisle_hi: int) -> list[int]:
    """Starts of as many ``item``-long slots as fit in ``length``, separated by random aisles."""
    starts, pos = [], 0
    while pos + item <= length:
        starts.append(pos)
        pos += item + int(rng.integers(aisle_lo, aisle_hi + 1))
    if starts:  # centre the row in the available length
        slack = length - (starts[-1] + item)
        starts = [s + slack // 2 for s in starts]
    return starts


def draw_open_office(p: OpenOfficeParams, rng: np.random.Generator) -> FloorPlan:
    """Draw one plan (see :class:`OpenOfficeParams`)."""
    v = p.vehicle()
    T, t, W, H = (p.cells(x) for x in (p.outer_wall_thickness, p.wall_thickness, p.width, p.height))
    plan = FloorPlan(W, H, p.resolution)
    depth = p.cells(p.side_room_depth) + int(rng.integers(-p.cells(0.4), p.cells(0.4) + 1))
    band = Box(T, H - T - depth, W - T, H - T)
    hall = Box(T, T, W - T, band.y0 - t)
    plan.carve(hall)
    names = list(SIDE_ROOMS)
    order = rng.permutation(len(names))
    for k, (a, b) in enumerate(split_length(rng, band.w, t, p.cells(3.2), p.cells(6.0))):
        name = names[order[k % len(names)]]
        label = name if k < len(names) else f"{name} {k // len(names) + 1}"
        items = [Item(n, p.cells(x), p.cells(y), wall) for n, x, y, wall in SIDE_ROOMS[name]]
        fit_out_room(plan, rng, Box(band.x0 + a, band.y0, band.x0 + b, band.y1), ["S"], label, items, p,
                     approach_chance=0.0, furniture_goal_chance=0.5)

    # Desk islands on a grid inside the wall aisle.
    margin = p.cells(p.wall_aisle)
    field = hall.expand(-margin)
    island_w, island_h = p.desks_per_island * p.cells(1.4), 2 * p.cells(0.8)
    aisle_lo, aisle_hi = p.cells(p.aisle_width), p.cells(p.max_aisle_width)
    xs = _sizes_along(rng, field.w, island_w, aisle_lo, aisle_hi)
    ys = _sizes_along(rng, field.h, island_h, aisle_lo, aisle_hi)
    desk = 0
    features = [OPEN_FEATURES[k] for k in rng.permutation(len(OPEN_FEATURES))]
    n_features = 0
    for j, y0 in enumerate(ys):
        for i, x0 in enumerate(xs):
            slot = Box(field.x0 + x0, field.y0 + y0, field.x0 + x0 + island_w, field.y0 + y0 + island_h)
            if rng.random() < p.island_chance:
                plan.add_furniture(slot)
                desk += 1
                if rng.random() < 0.6:
                    side = "S" if rng.random() < 0.5 else "N"
                    plan.add_spot(*facing_spot(slot, side, v), f"desk island {desk}")
            elif rng.random() < 0.7:
                name, fx, fy = features[n_features % len(features)]
                if n_features >= len(features):
                    name = f"{name} {n_features // len(features) + 1}"
                n_features += 1
                w, h = min(p.cells(fx), slot.w), min(p.cells(fy), slot.h)
                cx, cy = slot.centre
                box = Box(int(cx) - w // 2, int(cy) - h // 2, int(cx) - w // 2 + w, int(cy) - h // 2 + h)
                plan.add_furniture(box)
                plan.add_spot(*facing_spot(box, "S" if j == 0 else "N" if j == len(ys) - 1 else
                                           ("W" if i == 0 else "E"), v), name)
            else:
                cx, cy = slot.centre
                plan.add_spot(cx, cy, math.pi / 2 * int(rng.integers(4)), f"open space {i + 1}-{j + 1}")

    # Cabinets and a printer against the open area's walls, in the wall aisle.
    wall_items = [Item("printer", p.cells(1.0), p.cells(0.7)), Item("cabinets", p.cells(1.8), p.cells(0.45)),
                  Item("coat stand", p.cells(0.5), p.cells(0.5), goal=False),
                  Item("water cooler", p.cells(0.5), p.cells(0.5))]
    strips = {"S": Box(hall.x0, hall.y0, hall.x1, hall.y0 + margin),
              "W": Box(hall.x0, hall.y0 + margin, hall.x0 + margin, hall.y1 - margin),
              "E": Box(hall.x1 - margin, hall.y0 + margin, hall.x1, hall.y1 - margin)}
    for item in wall_items:
        wall = "SWE"[int(rng.integers(3))]
        found = place_item(rng, item, strips[wall], plan.furniture, [], v.passage, walls=(wall,))
        if found is not None:
            plan.add_furniture(found[0])
            if item.goal:
                plan.add_spot(*facing_spot(found[0], found[1], v), item.name)
    # The reception: where one walks in, facing the room.
    plan.add_spot(hall.centre[0], hall.y0 + margin // 2, math.pi / 2, "reception")
    return plan.mirrored(horizontal=bool(rng.random() < 0.5), vertical=bool(rng.random() < 0.5))
