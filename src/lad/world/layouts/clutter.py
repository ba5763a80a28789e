"""``cluttered_room``: one large room packed with boxes and shelves, crossed by aisles of varying width.

The room is cut by aisles running wall to wall in both directions; the blocks between them hold crates,
shelves and tables, or stay empty as clearings. Inner aisles are either *narrow*, exactly the minimum passage
(``vehicle_width + door_margin``, rounded up to a cell), or *wide*, room to turn in place. The aisles along
the walls are always wide, so every narrow aisle opens at both ends onto space where the wheelchair can turn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lad.core.errors import ConfigError
from lad.world.layouts.plan import Box, FloorPlan, GeneratorParams
from lad.world.layouts.rooms import Item, facing_spot, place_item

BLOCK_NAMES = ("crates", "shelving", "pallet stack", "workbench", "boxes", "table")


@dataclass(frozen=True, kw_only=True)
class ClutteredRoomParams(GeneratorParams):
    """A room full of obstacles separated by narrow and wide aisles."""

    wide_aisle: float = 2.0  # [m] narrowest "wide" aisle (the vehicle turns in place in it)
    max_wide_aisle: float = 2.6  # [m]
    min_block: float = 1.2  # [m] side of a block of clutter
    max_block: float = 3.2  # [m]
    narrow_chance: float = 0.5  # inner aisles at exactly the minimum passage width
    clearing_chance: float = 0.15  # blocks left empty
    split_chance: float = 0.35  # blocks split in two by a narrow gap

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        turn = 2 * math.hypot(max(self.vehicle_front, self.vehicle_rear), 0.5 * self.vehicle_width)
        if self.wide_aisle < turn:
            raise ConfigError(owner, "wide_aisle", self.wide_aisle,
                              f">= {turn:.2f} m, the circle the vehicle sweeps turning in place")
        if self.max_wide_aisle < self.wide_aisle:
            raise ConfigError(owner, "max_wide_aisle", self.max_wide_aisle, f">= wide_aisle = {self.wide_aisle}")
        if self.max_block < self.min_block:
            raise ConfigError(owner, "max_block", self.max_block, f">= min_block = {self.min_block}")
        for name in ("narrow_chance", "clearing_chance", "split_chance"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(owner, name, getattr(self, name), "a probability in [0, 1]")
        if min(self.width, self.height) < 2 * self.max_wide_aisle + self.max_block + 1.0:
            raise ConfigError(owner, "width", min(self.width, self.height),
                              f">= {2 * self.max_wide_aisle + self.max_block + 1.0:.2f} m")


def _cut(rng: np.random.Generator, p: ClutteredRoomParams, length: int) -> tuple[list[tuple[int, int]], list[bool]]:
    """Blocks ``(start, end)`` [cells] along one axis of the room and whether each inner aisle is narrow."""
    narrow, wide_lo, wide_hi = p.vehicle().passage, p.cells(p.wide_aisle), p.cells(p.max_wide_aisle)
    block_lo, block_hi = p.cells(p.min_block), p.cells(p.max_block)
    blocks: list[tuple[int, int]] = []
    narrows: list[bool] = []
    pos = int(rng.integers(wide_lo, wide_hi + 1))  # the aisle along the wall
    while True:
        size = int(rng.integers(block_lo, block_hi + 1))
        if pos + size + wide_lo > length:
            break
        blocks.append((pos, pos + size))
        is_narrow = bool(rng.random() < p.narrow_chance)
        aisle = narrow if is_narrow else int(rng.integers(wide_lo, wide_hi + 1))
        narrows.append(is_narrow)
        pos += size + aisle
    room_left = length - pos - wide_lo  # one more, smaller block if it fits
    if blocks and room_left >= block_lo:
        blocks.append((pos, pos + min(room_left, block_hi)))
        narrows.append(False)
    narrows = narrows[:-1]  # the last aisle runs along the far wall and stays wide
    # Spread what is left over the two wall aisles, so the clutter sits in the middle of the room.
    if blocks:
        shift = (length - wide_lo - blocks[-1][1]) // 2
        blocks = [(a + shift, b + shift) for a, b in blocks]
    return blocks, narrows


def draw_cluttered_room(p: ClutteredRoomParams, rng: np.random.Generator) -> FloorPlan:
    """Draw one plan (see :class:`ClutteredRoomParams`)."""
    v = p.vehicle()
    T, W, H = p.cells(p.outer_wall_thickness), p.cells(p.width), p.cells(p.height)
    plan = FloorPlan(W, H, p.resolution)
    room = Box(T, T, W - T, H - T)
    plan.carve(room)
    cols, narrow_x = _cut(rng, p, room.w)
    rows, narrow_y = _cut(rng, p, room.h)
    wall_spots = _wall_clutter(plan, rng, p, room, cols, rows)
    number = 0
    block_spots = []
    for j, (y0, y1) in enumerate(rows):
        for i, (x0, x1) in enumerate(cols):
            block = Box(room.x0 + x0, room.y0 + y0, room.x0 + x1, room.y0 + y1)
            r = rng.random()
            if r < p.clearing_chance:
                block_spots.append((block.centre[0], block.centre[1], math.pi / 2 * int(rng.integers(4)),
                                    f"clearing {i + 1}-{j + 1}"))
                continue
            number += 1
            name = BLOCK_NAMES[int(rng.integers(len(BLOCK_NAMES)))]
            for box in _fill_block(rng, p, block, narrow_x, narrow_y, i, j, len(cols), len(rows)):
                plan.add_furniture(box)
            # Someone would drive up to a block from a wide aisle next to it.
            sides = [s for s, ok in (("S", j == 0 or not narrow_y[j - 1]),
                                     ("N", j == len(rows) - 1 or not narrow_y[j]),
                                     ("W", i == 0 or not narrow_x[i - 1]),
                                     ("E", i == len(cols) - 1 or not narrow_x[i])) if ok]
            if sides:
                side = sides[int(rng.integers(len(sides)))]
                target = _face_box(plan, block, side)
                block_spots.append((*facing_spot(target, side, v), f"{name} {number}"))
    # Entrances to narrow aisles, facing into them, from the wall aisle where they start.
    entrance_spots = []
    back = v.front + v.standoff
    for k, is_narrow in enumerate(narrow_x):
        if is_narrow:
            x = room.x0 + cols[k][1] + v.passage / 2
            y = room.y0 + rows[0][0] - back
            entrance_spots.append((x, y, math.pi / 2, f"narrow aisle {len(entrance_spots) + 1}"))
    for k, is_narrow in enumerate(narrow_y):
        if is_narrow:
            y = room.y0 + rows[k][1] + v.passage / 2
            x = room.x0 + cols[0][0] - back
            entrance_spots.append((x, y, 0.0, f"narrow aisle {len(entrance_spots) + 1}"))
    order = rng.permutation(len(block_spots))
    chosen = [block_spots[i] for i in order[:8]]
    for spot in chosen + entrance_spots[:4] + wall_spots:
        plan.add_spot(*spot)
    for name, x, y, yaw in (("south-west corner", room.x0 + back + v.rear, room.y0 + back + v.rear, math.pi / 4),
                            ("north-east corner", room.x1 - back - v.rear, room.y1 - back - v.rear, -3 * math.pi / 4)):
        plan.add_spot(x, y, yaw, name)
    return plan.mirrored(horizontal=bool(rng.random() < 0.5), vertical=bool(rng.random() < 0.5))


def _fill_block(rng: np.random.Generator, p: ClutteredRoomParams, block: Box, narrow_x: list[bool],
                narrow_y: list[bool], i: int, j: int, n_cols: int, n_rows: int) -> list[Box]:
    """Boxes filling a block; sides on narrow aisles stay flush so those aisles keep the minimum width."""
    v = p.vehicle()
    # Inset the sides facing wide aisles a little, for variety; never more than keeps the block solid.
    on_narrow = {"S": j > 0 and narrow_y[j - 1], "N": j < n_rows - 1 and narrow_y[j],
                 "W": i > 0 and narrow_x[i - 1], "E": i < n_cols - 1 and narrow_x[i]}
    inset = {s: 0 if on_narrow[s] else int(rng.integers(0, p.cells(0.3) + 1)) for s in on_narrow}
    x0, x1 = block.x0 + inset["W"], block.x1 - inset["E"]
    y0, y1 = block.y0 + inset["S"], block.y1 - inset["N"]
    if x1 - x0 < p.cells(0.5) or y1 - y0 < p.cells(0.5):
        x0, x1, y0, y1 = block.x0, block.x1, block.y0, block.y1
    box = Box(x0, y0, x1, y1)
    gap = v.passage
    if rng.random() < p.split_chance:
        # Split along the longer side by a gap exactly as wide as the minimum passage.
        if box.w >= box.h and box.w >= 2 * p.cells(0.5) + gap:
            cut = int(rng.integers(box.x0 + p.cells(0.5), box.x1 - p.cells(0.5) - gap + 1))
            return [Box(box.x0, box.y0, cut, box.y1), Box(cut + gap, box.y0, box.x1, box.y1)]
        if box.h > box.w and box.h >= 2 * p.cells(0.5) + gap:
            cut = int(rng.integers(box.y0 + p.cells(0.5), box.y1 - p.cells(0.5) - gap + 1))
            return [Box(box.x0, box.y0, box.x1, cut), Box(box.x0, cut + gap, box.x1, box.y1)]
    return [box]


def _face_box(plan: FloorPlan, block: Box, side: str) -> Box:
    """The part of a block's filled cells facing ``side`` (its outer face), as a box for goal placement."""
    cells = plan.solid[block.y0:block.y1, block.x0:block.x1]
    ys, xs = np.nonzero(cells)
    return Box(block.x0 + int(xs.min()), block.y0 + int(ys.min()), block.x0 + int(xs.max()) + 1,
               block.y0 + int(ys.max()) + 1)


def _wall_clutter(plan: FloorPlan, rng: np.random.Generator, p: ClutteredRoomParams, room: Box,
                  cols: list[tuple[int, int]], rows: list[tuple[int, int]]) -> list[tuple]:
    """Cabinets against the outer walls where the wall aisle is wide enough to keep a wide aisle beside them."""
    v = p.vehicle()
    wide = p.cells(p.wide_aisle)
    depth = p.cells(0.5)
    strips = {"S": Box(room.x0, room.y0, room.x1, room.y0 + rows[0][0]),
              "N": Box(room.x0, room.y0 + rows[-1][1], room.x1, room.y1),
              "W": Box(room.x0, room.y0 + rows[0][0], room.x0 + cols[0][0], room.y0 + rows[-1][1]),
              "E": Box(room.x0 + cols[-1][1], room.y0 + rows[0][0], room.x1, room.y0 + rows[-1][1])}
    spots = []
    for side, strip in strips.items():
        aisle = strip.h if side in ("S", "N") else strip.w
        if aisle - depth < wide:
            continue
        item = Item("cabinet", p.cells(1.2), depth)
        found = place_item(rng, item, strip, plan.furniture, [], v.passage, walls=(side,))
        if found is not None:
            plan.add_furniture(found[0])
            wall = {"S": "south", "N": "north", "W": "west", "E": "east"}[side]
            spots.append((*facing_spot(found[0], found[1], v), f"cabinet on the {wall} wall"))
    return spots
