"""``apartment``: a flat of a hall, living room, kitchen, bedrooms, bathroom and study, joined by doors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lad.core.errors import ConfigError
from lad.world.layouts.plan import Box, FloorPlan, GeneratorParams
from lad.world.layouts.rooms import Item, entry_zone, fit_out_room, open_door, split_length

# Furniture by room, in the order it is placed (big pieces first): (name, along [m], depth [m], wall).
FURNITURE: dict[str, list[tuple[str, float, float, bool]]] = {
    "living room": [("sofa", 2.0, 0.9, True), ("TV unit", 1.6, 0.45, True), ("coffee table", 1.0, 0.6, False),
                    ("armchair", 0.8, 0.8, True), ("bookshelf", 1.2, 0.35, True)],
    "kitchen": [("counter", 2.4, 0.6, True), ("dining table", 1.4, 0.9, False), ("fridge", 0.7, 0.7, True),
                ("cupboard", 1.2, 0.6, True)],
    "bedroom": [("bed", 1.6, 2.0, True), ("wardrobe", 1.8, 0.6, True), ("chest of drawers", 1.0, 0.5, True),
                ("bedside table", 0.5, 0.45, True)],
    "bathroom": [("shower", 0.9, 0.9, True), ("washbasin", 0.6, 0.5, True), ("toilet", 0.45, 0.7, True)],
    "study": [("desk", 1.4, 0.7, True), ("bookshelf", 1.6, 0.4, True), ("armchair", 0.8, 0.8, True)],
}


@dataclass(frozen=True, kw_only=True)
class ApartmentParams(GeneratorParams):
    """A hall across the flat; living room and kitchen on one side, bedrooms, bathroom and study on the other.

    The living room and kitchen are also joined by a wide opening.
    """

    width: float = 16.0  # [m]
    height: float = 12.0  # [m]
    hall_width: float = 1.9  # [m]
    max_furniture: int = 4  # pieces per room

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        if self.hall_width < 2 * self.vehicle_front + 0.2:
            raise ConfigError(owner, "hall_width", self.hall_width,
                              f">= {2 * self.vehicle_front + 0.2:.2f} m so the vehicle can turn in it")
        needed = 2 * self.outer_wall_thickness + self.hall_width + 2 * self.wall_thickness + 7.6
        if self.height < needed:
            raise ConfigError(owner, "height", self.height, f">= {needed:.2f} m")
        if self.width < 10.0:
            raise ConfigError(owner, "width", self.width, ">= 10 m")


def _items(p: GeneratorParams, kind: str) -> list[Item]:
    return [Item(n, p.cells(a), p.cells(d), wall) for n, a, d, wall in FURNITURE[kind]][:p.max_furniture]


def draw_apartment(p: ApartmentParams, rng: np.random.Generator) -> FloorPlan:
    """Draw one plan (see :class:`ApartmentParams`)."""
    v = p.vehicle()
    T, t, W, H, hw = (p.cells(x) for x in (p.outer_wall_thickness, p.wall_thickness, p.width, p.height,
                                             p.hall_width))
    plan = FloorPlan(W, H, p.resolution)
    avail = H - 2 * T - hw - 2 * t
    top = int(round(avail * rng.uniform(0.5, 0.58)))
    yh = T + (avail - top) + t
    hall = Box(T, yh, W - T, yh + hw)
    plan.carve(hall)
    back = v.front + v.standoff
    plan.add_spot(hall.x0 + back, hall.centre[1], np.pi, "entrance", required=True)
    plan.add_spot(hall.x1 - back, hall.centre[1], 0.0, "end of the hall")

    # Living room and kitchen, with a wide opening between them.
    upper = Box(T, hall.y1 + t, W - T, H - T)
    split = upper.x0 + int(round(upper.w * rng.uniform(0.55, 0.65)))
    living, kitchen = Box(upper.x0, upper.y0, split, upper.y1), Box(split + t, upper.y0, upper.x1, upper.y1)
    plan.carve(living)
    plan.carve(kitchen)
    centre, width = open_door(plan, rng, living, "E", p, extra_widths=(0.4, 0.6, 0.8))
    opening = [entry_zone(living, "E", centre, width, v), entry_zone(kitchen, "W", centre, width, v)]
    for room, kind in ((living, "living room"), (kitchen, "kitchen")):
        fit_out_room(plan, rng, room, ["S"], kind, _items(p, kind), p, approach_chance=0.0,
                     furniture_goal_chance=1.0, furniture_goals=2, keepouts=tuple(opening))

    # Bedrooms, bathroom and study below the hall.
    lower = Box(T, T, W - T, hall.y0 - t)
    parts = split_length(rng, lower.w, t, p.cells(3.2), p.cells(5.0))
    kinds = ["bedroom", "bathroom", "study", "bedroom"][:len(parts)] + ["study"] * max(0, len(parts) - 4)
    kinds = [kinds[i] for i in rng.permutation(len(kinds))]
    seen: dict[str, int] = {}
    for (a, b), kind in zip(parts, kinds, strict=True):
        seen[kind] = seen.get(kind, 0) + 1
        label = kind if seen[kind] == 1 else f"{kind} {seen[kind]}"
        fit_out_room(plan, rng, Box(lower.x0 + a, lower.y0, lower.x0 + b, lower.y1), ["N"], label,
                     _items(p, kind), p, approach_chance=0.15, furniture_goal_chance=1.0, furniture_goals=2)
    return plan.mirrored(horizontal=bool(rng.random() < 0.5), vertical=bool(rng.random() < 0.5))
