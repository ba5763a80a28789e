"""A large SLAM-like map, made here: a procedural building drawn as a grey, noisy map_server image.

Tests and benchmarks need a map of a whole building of the kind gmapping or Cartographer produce — tens of
thousands of segments once traced — without downloading one. :func:`draw_slam_building` draws it:

1. **The building.** A rectangle of ``width`` x ``height`` [m] in a sea of unknown grey; inside it, east-west
   corridors every two rows of rooms, a north-south corridor at each end, rooms of random widths along the
   corridors, each with one door onto its corridor, and a few pieces of furniture in most rooms.
2. **The noise a SLAM map has.** Walls are drawn with ragged faces (cells of the wall's surface added or
   taken away at random, never through the wall), the cells next to walls take grey values between free and
   occupied (some fall in map_server's unknown band), furniture casts unknown shadows, and single-cell
   speckles of occupied and unknown dot the free space. Grey values follow map_saver's image convention
   (254 free, 0 occupied, 205 unknown).
3. **Goals** at the middle of rooms (facing their doors) and in the corridors, kept clear of noise, and
   verified for the wheelchair's footprint by :mod:`lad.world.reachability`; a goal that is not reachable is
   dropped.

:func:`write_slam_course` writes ``map.pgm``, ``map.yaml`` (nav2's thresholds) and a course file ``course.yaml``
that loads the map through map_server and traces it, as a user's own map would be. The drawing is a pure
function of its parameters and seed.

Example:
    >>> course_path = write_slam_course("/tmp/slam", seed=0)  # doctest: +SKIP
    >>> course = load_course(course_path)  # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from lad.core.errors import ConfigError
from lad.core.types import Pose2D

FREE_PIXEL, OCCUPIED_PIXEL, UNKNOWN_PIXEL = 254, 0, 205
NAV2_OCCUPIED_THRESH, NAV2_FREE_THRESH = 0.65, 0.25


@dataclass(frozen=True, kw_only=True)
class SlamBuildingParams:
    """Size and noise of a drawn SLAM-like building (lengths [m], probabilities per cell)."""

    width: float = 100.0  # [m] the building, east-west
    height: float = 100.0  # [m] north-south
    resolution: float = 0.05  # [m / pixel]
    margin: float = 2.0  # [m] unknown around the building
    corridor: float = 2.4  # [m] corridor width
    room_depth: float = 6.0  # [m] from corridor to the wall between two rows of rooms
    room_width: tuple[float, float] = (3.6, 7.0)  # [m] range of room widths
    wall: float = 0.15  # [m] wall thickness
    door: float = 1.3  # [m] door width
    ragged: float = 0.35  # probability a wall-surface cell is added or removed
    grey: float = 0.5  # probability a cell beside a wall takes a grey value
    speckle: float = 4e-4  # probability a free cell is a speckle (occupied or unknown)
    furniture: int = 3  # pieces of furniture per room at most

    def __post_init__(self) -> None:
        for name in ("width", "height", "resolution", "corridor", "room_depth", "wall", "door"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError("SlamBuildingParams", name, value, "a positive length in metres")
        if self.width < 20 or self.height < 2 * self.room_depth + 2 * self.corridor + 1:
            raise ConfigError("SlamBuildingParams", "width/height", (self.width, self.height),
                              f"at least 20 m by {2 * self.room_depth + 2 * self.corridor + 1:g} m")
        for name in ("ragged", "grey", "speckle"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError("SlamBuildingParams", name, value, "a probability in [0, 1]")


@dataclass(frozen=True)
class SlamBuilding:
    """A drawn building: the image in map_server's row order (top row first) and the goal candidates."""

    pixels: np.ndarray  # (H, W) uint8 grey image, row 0 the top (north) edge
    resolution: float  # [m / pixel]
    goals: list[Pose2D]  # candidates, map frame (origin at the image's lower-left corner)
    labels: list[str]


def draw_slam_building(params: SlamBuildingParams | None = None, seed: int = 0) -> SlamBuilding:
    """Draw the building of ``params`` for ``seed`` (see the module docstring)."""
    p = params or SlamBuildingParams()
    rng = np.random.default_rng(seed)
    res = p.resolution

    def cells(metres: float) -> int:
        return max(1, int(round(metres / res)))

    margin, wall, corridor, door = cells(p.margin), cells(p.wall), cells(p.corridor), cells(p.door)
    bw, bh = cells(p.width), cells(p.height)
    w, h = bw + 2 * margin, bh + 2 * margin
    # Rows are y (row 0 at the bottom) while drawing; the image is flipped at the end.
    solid = np.zeros((h, w), dtype=bool)
    inside = np.zeros((h, w), dtype=bool)
    keep_clear = np.zeros((h, w), dtype=bool)  # around goals: no noise
    x0, y0, x1, y1 = margin, margin, margin + bw, margin + bh
    inside[y0:y1, x0:x1] = True
    solid[y0:y1, x0:x1] = True  # carve the free space out of a solid block
    free = np.zeros((h, w), dtype=bool)

    def carve(cx0, cy0, cx1, cy1):
        free[max(cy0, y0 + wall):min(cy1, y1 - wall), max(cx0, x0 + wall):min(cx1, x1 - wall)] = True

    goals: list[tuple[float, float, float]] = []
    labels: list[str] = []
    depth = cells(p.room_depth)
    band = corridor + 2 * depth + 3 * wall  # a corridor, the two rows of rooms beside it and the wall above
    west, east = x0 + wall, x1 - wall
    side = corridor  # north-south corridors at both ends
    carve(west, y0, west + side, y1)
    carve(east - side, y0, east, y1)
    rooms_x0, rooms_x1 = west + side + wall, east - side - wall
    n_bands = max(1, (bh - 2 * wall) // band)
    spare = (bh - 2 * wall) - n_bands * band
    if spare > wall:  # what is left over: open halls along the south and north walls
        carve(west, y0, east, y0 + wall + spare // 2 - wall)
        carve(west, y0 + wall + spare // 2 + n_bands * band, east, y1)
    furniture = []
    for k in range(n_bands):
        base = y0 + wall + spare // 2 + k * band
        cy0 = base + depth + wall
        carve(west, cy0, east, cy0 + corridor)  # the corridor
        goals.append((res * (0.5 * (west + east)), res * (cy0 + 0.5 * corridor), 0.0))
        labels.append(f"corridor {k + 1}")
        for row, (ry0, ry1, door_side) in enumerate(((base, base + depth, "N"),
                                                     (cy0 + corridor + wall, cy0 + corridor + wall + depth, "S"))):
            x = rooms_x0
            while x < rooms_x1 - cells(p.room_width[0]):
                rw = cells(rng.uniform(*p.room_width))
                rx1 = min(x + rw, rooms_x1)
                if rooms_x1 - rx1 < cells(p.room_width[0]):
                    rx1 = rooms_x1
                carve(x, ry0, rx1, ry1)
                centre = x + rng.integers(door // 2 + wall, max(door // 2 + wall + 1, rx1 - x - door // 2 - wall))
                d0, d1 = centre - door // 2, centre - door // 2 + door
                if door_side == "N":
                    carve(d0, ry1 - 1, d1, cy0 + 1)
                else:
                    carve(d0, cy0 + corridor - 1, d1, ry0 + 1)
                gx, gy = 0.5 * (x + rx1), 0.5 * (ry0 + ry1)
                yaw = math.pi / 2 if door_side == "N" else -math.pi / 2
                goals.append((res * gx, res * gy, yaw))
                labels.append(f"room {k + 1}.{row + 1}.{len(goals)}")
                clear = cells(1.6)
                keep_clear[int(gy) - clear:int(gy) + clear, int(gx) - clear:int(gx) + clear] = True
                # The way through the door stays free of noise (a speckle in it would shut the room).
                lo_row, hi_row = (ry1 - cells(1.0), cy0 + cells(1.0)) if door_side == "N" else \
                    (cy0 + corridor - cells(1.0), ry0 + cells(1.0))
                keep_clear[lo_row:hi_row, d0 - cells(0.6):d1 + cells(0.6)] = True
                for _ in range(int(rng.integers(0, p.furniture + 1))):
                    fw, fh = cells(rng.uniform(0.5, 1.6)), cells(rng.uniform(0.4, 0.9))
                    fx = int(rng.integers(x + wall + 2, max(x + wall + 3, rx1 - fw - 2)))
                    fy = int(rng.integers(ry0 + 2, max(ry0 + 3, ry1 - fh - 2)))
                    furniture.append((fx, fy, fx + fw, fy + fh))
                x = rx1 + wall
    for k in range(2):  # the end corridors' goals
        goals.append((res * (west + 0.5 * side if k == 0 else east - 0.5 * side), res * 0.5 * (y0 + y1),
                      math.pi / 2))
        labels.append("west corridor" if k == 0 else "east corridor")
    for gx, gy, _ in goals:
        c, r, clear = int(gx / res), int(gy / res), cells(1.2)
        keep_clear[r - clear:r + clear, c - clear:c + clear] = True
    solid &= ~free
    for fx0, fy0, fx1, fy1 in furniture:
        box = np.zeros_like(solid)
        box[fy0:fy1, fx0:fx1] = True
        if not (box & keep_clear).any():
            solid |= box & free
    pixels = _noisy_image(solid, inside, keep_clear, p, rng)
    return SlamBuilding(pixels=pixels[::-1].copy(), resolution=res,
                        goals=[Pose2D(round(x, 4), round(y, 4), yaw) for x, y, yaw in goals], labels=labels)


def _noisy_image(solid: np.ndarray, inside: np.ndarray, keep_clear: np.ndarray, p: SlamBuildingParams,
                 rng: np.random.Generator) -> np.ndarray:
    """Grey pixels ``(H, W)`` (rows bottom-up) of ``solid`` with ragged walls, grey halos and speckles."""
    h, w = solid.shape
    up, down = np.zeros_like(solid), np.zeros_like(solid)
    up[:-1], down[1:] = solid[1:], solid[:-1]
    left, right = np.zeros_like(solid), np.zeros_like(solid)
    left[:, :-1], right[:, 1:] = solid[:, 1:], solid[:, :-1]
    touching = up | down | left | right  # a cell with a solid 4-neighbour
    surface_free = touching & ~solid & inside & ~keep_clear  # free cells on a wall's face
    surface_solid = solid & ~(up & down & left & right)  # solid cells on a face
    wall = solid.copy()
    wall |= surface_free & (rng.random(solid.shape) < 0.5 * p.ragged)  # bumps
    # Taking a face cell away never opens the wall: only cells whose opposite neighbour is solid too go.
    through = (up & down) | (left & right)
    wall &= ~(surface_solid & through & ~keep_clear & (rng.random(solid.shape) < 0.5 * p.ragged))
    pixels = np.full(solid.shape, FREE_PIXEL, dtype=np.uint8)
    pixels[~inside] = UNKNOWN_PIXEL
    pixels[wall] = OCCUPIED_PIXEL
    # Grey halos beside the walls: occupancy probabilities between free and occupied, some in the unknown band.
    near = np.zeros_like(wall)
    near[:-1] |= wall[1:]
    near[1:] |= wall[:-1]
    near[:, :-1] |= wall[:, 1:]
    near[:, 1:] |= wall[:, :-1]
    halo = near & ~wall & inside & ~keep_clear & (rng.random(solid.shape) < p.grey)
    occupancy = rng.uniform(0.05, 0.6, size=int(halo.sum()))  # probability; pixel = 254 * (1 - p)
    pixels[halo] = np.round(255.0 * (1.0 - occupancy)).clip(0, 254).astype(np.uint8)
    # Speckles in the free space: laser noise (occupied) and unseen spots (unknown).
    open_space = (pixels == FREE_PIXEL) & inside & ~keep_clear
    speckle = open_space & (rng.random(solid.shape) < p.speckle)
    kind = rng.random(solid.shape) < 0.5
    pixels[speckle & kind] = OCCUPIED_PIXEL
    pixels[speckle & ~kind] = UNKNOWN_PIXEL
    return pixels


def write_slam_course(directory, footprint, *, seed: int = 0, params: SlamBuildingParams | None = None,
                      name: str = "slam-building", n_goals: int = 12) -> Path:
    """Draw a building and write ``map.pgm``, ``map.yaml`` and ``course.yaml`` into ``directory``.

    The course's goals are the candidates the wheelchair's ``footprint`` ``(M, 2)`` [m] can reach from one
    another (and turn in place at), spread
    over the building (at most ``n_goals``); track 1 visits them in a loop, track 2 goes there and back
    between the two farthest apart. Returns the course file's path.
    """
    from lad.world.course_yaml import load_course
    from lad.world.mapserver import load_map
    from lad.world.reachability import ConfigurationSpace

    p = params or SlamBuildingParams()
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    building = draw_slam_building(p, seed)
    h, w = building.pixels.shape
    header = f"P5\n# lad SLAM-like building, seed {seed}, {p.resolution} m/pixel\n{w} {h}\n255\n"
    (out / "map.pgm").write_bytes(header.encode("ascii") + building.pixels.tobytes())
    (out / "map.yaml").write_text(
        f"image: map.pgm\nmode: trinary\nresolution: {p.resolution}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        f"occupied_thresh: {NAV2_OCCUPIED_THRESH}\nfree_thresh: {NAV2_FREE_THRESH}\n", encoding="utf-8")
    grid = load_map(out / "map.yaml")
    space = ConfigurationSpace.build(grid, footprint)
    components = [0 if space.sweep_collides(g.x, g.y, g.yaw, g.yaw + 2 * math.pi) else space.component_of(g)
                  for g in building.goals]
    counted = [c for c in components if c]
    if not counted:
        raise ConfigError("write_slam_course", "params", p, "a building the footprint fits in (wider doors)")
    main = max(set(counted), key=counted.count)
    reachable = [(g, lab) for g, lab, c in zip(building.goals, building.labels, components, strict=True)
                 if c == main]
    chosen = _spread(reachable, n_goals)
    goals = {i + 1: g for i, (g, _) in enumerate(chosen)}
    labels = {i + 1: lab for i, (_, lab) in enumerate(chosen)}
    ids = list(goals)
    far = max(((a, b) for a in ids for b in ids if a < b),
              key=lambda ab: math.hypot(goals[ab[0]].x - goals[ab[1]].x, goals[ab[0]].y - goals[ab[1]].y))
    tracks = {1: ids + [ids[0]], 2: [far[0], far[1], far[0]]}
    course_path = out / "course.yaml"
    data = {"name": name,
            "description": f"A SLAM-like building ({p.width:g} x {p.height:g} m, seed {seed}), drawn grey and noisy "
                           "by lad.world.slam_map and traced on load",
            "map": {"map_server": "map.yaml"},
            "goals": {gid: {"pose": [float(g.x), float(g.y), round(float(g.yaw), 6)], "label": labels[gid]}
                      for gid, g in goals.items()},
            "tracks": tracks}
    course_path.write_text(f"# lad course {name!r}, written by lad.world.slam_map (seed {seed})\n"
                           + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110),
                           encoding="utf-8")
    load_course(course_path)  # it must load as written
    return course_path


def _spread(candidates: list[tuple[Pose2D, str]], n: int) -> list[tuple[Pose2D, str]]:
    """Up to ``n`` candidates chosen far from one another (farthest-point order from the first)."""
    if len(candidates) <= n:
        return candidates
    chosen = [0]
    xy = np.array([[g.x, g.y] for g, _ in candidates])
    distance = np.hypot(*(xy - xy[0]).T)
    while len(chosen) < n:
        k = int(np.argmax(distance))
        chosen.append(k)
        distance = np.minimum(distance, np.hypot(*(xy - xy[k]).T))
    return [candidates[k] for k in chosen]
