"""A SLAM-like map, made here: a procedural building drawn as a grey, noisy map_server image.

Tests, benchmarks and the README's tour need maps of the kind gmapping, Cartographer or nav2_bringup's
map_saver write — a whole building, tens of thousands of segments once traced — without downloading one.
:func:`draw_slam_building` draws it in two steps:

1. **The building.** A rectangle of ``width`` x ``height`` [m] in a sea of unknown grey; inside it, east-west
   corridors every two rows of rooms, a north-south corridor at each end, rooms of random widths along the
   corridors, each with one door onto its corridor, and a few pieces of furniture in most rooms.
2. **The noise a SLAM map has** (:func:`slam_pixels`, the one noise model). Walls are drawn with ragged faces
   (cells of the wall's surface added or taken away at random, never through the wall) in black to dark grey;
   the cells next to walls take grey values between free and occupied (some fall in map_server's unknown
   band); single-cell speckles of occupied and unknown dot the free space, and free cells are white to light
   grey. Grey values follow map_saver's image convention (254 free, 0 occupied, 205 unknown), and the YAML
   carries nav2_bringup's thresholds (``free_thresh: 0.25``, ``occupied_thresh: 0.65``), under which
   map_server reads the unknown grey 205 (occupancy probability 0.196) as *free*: the unknown outside the
   building becomes free space no one can drive to (:func:`lad.world.mapserver.grey_free_cells` tells it
   apart).

:func:`write_slam_map` writes the bare map, ``NAME.pgm`` and ``NAME.yaml``, as a SLAM tool does; goals come
from :func:`lad.world.goal_placement.place_goals`, as on a user's own map (``lad world slam-building --goals
N`` does both). The drawing is a pure function of its parameters and seed.

Example:
    >>> map_yaml = write_slam_map("/tmp/slam", SlamBuildingParams(width=24, height=20), seed=0)  # doctest: +SKIP
    >>> course = place_goals(course_from_map(map_yaml), footprint, 8)  # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lad.core.errors import ConfigError

FREE_PIXEL, OCCUPIED_PIXEL, UNKNOWN_PIXEL = 254, 0, 205
MAX_PIXELS = 10_000  # a side of the image at most (10,000 x 10,000 is 100 M cells, 800 MB as float64)
NAV2_OCCUPIED_THRESH, NAV2_FREE_THRESH = 0.65, 0.25  # nav2_bringup's maps (and map_saver's default)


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
        if self.width < 20:
            raise ConfigError("SlamBuildingParams", "width", self.width, "at least 20 m")
        least_height = 2 * self.room_depth + 2 * self.corridor + 1  # two rows of rooms and their corridors
        if self.height < least_height:
            raise ConfigError("SlamBuildingParams", "height", self.height, f"at least {least_height:g} m")
        if not (math.isfinite(self.margin) and self.margin >= 0):
            raise ConfigError("SlamBuildingParams", "margin", self.margin, "a length >= 0 in metres")
        side = max(self.width, self.height) + 2 * self.margin
        if side / self.resolution > MAX_PIXELS:
            raise ConfigError("SlamBuildingParams", "resolution", self.resolution,
                              f"at least {side / MAX_PIXELS:.3g} m per pixel for a {side:g} m map (at most "
                              f"{MAX_PIXELS:,} pixels a side), or a smaller width/height")
        for name in ("ragged", "grey", "speckle"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ConfigError("SlamBuildingParams", name, value, "a probability in [0, 1]")


def draw_slam_building(params: SlamBuildingParams | None = None, seed: int = 0) -> np.ndarray:
    """The grey image ``(H, W)`` uint8 of the building of ``params`` for ``seed`` (see the module docstring),
    in map_server's row order: row 0 is the top (north) edge; the map's origin is its lower-left corner."""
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
    keep_clear = np.zeros((h, w), dtype=bool)  # the ways through the doors: no noise
    x0, y0, x1, y1 = margin, margin, margin + bw, margin + bh
    inside[y0:y1, x0:x1] = True
    solid[y0:y1, x0:x1] = True  # carve the free space out of a solid block
    free = np.zeros((h, w), dtype=bool)

    def carve(cx0, cy0, cx1, cy1):
        free[max(cy0, y0 + wall):min(cy1, y1 - wall), max(cx0, x0 + wall):min(cx1, x1 - wall)] = True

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
        for ry0, ry1, door_side in ((base, base + depth, "N"), (cy0 + corridor + wall, cy0 + corridor + wall + depth,
                                                                "S")):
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
    solid &= ~free
    for fx0, fy0, fx1, fy1 in furniture:
        box = np.zeros_like(solid)
        box[fy0:fy1, fx0:fx1] = True
        if not (box & keep_clear).any():
            solid |= box & free
    return np.ascontiguousarray(slam_pixels(solid, inside, keep_clear, p, rng)[::-1])


def slam_pixels(solid: np.ndarray, inside: np.ndarray, keep_clear: np.ndarray, params: SlamBuildingParams,
                rng: np.random.Generator) -> np.ndarray:
    """The grey image ``(H, W)`` uint8 a SLAM scan makes of a building (rows bottom-up, as the masks).

    Args:
        solid: ``(H, W)`` bool, the building's walls and furniture.
        inside: ``(H, W)`` bool, the building's extent: what lies outside stays unknown (205).
        keep_clear: ``(H, W)`` bool, cells the noise leaves alone (the ways through the doors).
        params: the noise's probabilities (``ragged``, ``grey``, ``speckle``).
        rng: the noise's source.

    Walls get ragged faces (a face cell added or removed with probability ``ragged / 2`` each, never through
    the wall), black to dark grey (p > 0.72, above nav2's occupied threshold); cells beside a wall take a grey
    value with probability ``grey`` (occupancy 0.05-0.6: free, unknown or, rarely, occupied under nav2's
    thresholds); free cells are white or light grey (p < 0.075), with speckles of occupied and unknown
    (probability ``speckle``).
    """
    p = params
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
    light = inside & (rng.random(solid.shape) < 0.3)  # light grey in the free space: p = 1 - v/255 < 0.075
    pixels[light] = rng.integers(236, 255, size=int(light.sum()))
    pixels[~inside] = UNKNOWN_PIXEL
    pixels[wall] = rng.integers(0, 70, size=int(wall.sum()))  # p > 0.72 > occupied_thresh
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
    open_space = ~wall & ~halo & inside & ~keep_clear
    speckle = open_space & (rng.random(solid.shape) < p.speckle)
    kind = rng.random(solid.shape) < 0.5
    pixels[speckle & kind] = OCCUPIED_PIXEL
    pixels[speckle & ~kind] = UNKNOWN_PIXEL
    return pixels


def write_slam_map(directory, params: SlamBuildingParams | None = None, *, seed: int = 0,
                   name: str = "map") -> Path:
    """Draw a building and write the bare map ``NAME.pgm`` and ``NAME.yaml`` (nav2's thresholds) into
    ``directory`` (created if missing), as map_saver would; returns the YAML file's path.

    ``lad world show|check|goals`` and :func:`lad.world.course_yaml.course_from_map` take it as it is.
    """
    p = params or SlamBuildingParams()
    if not (isinstance(name, str) and name and "/" not in name):
        raise ConfigError("write_slam_map", "name", name, "a file stem without '/', e.g. map")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    pixels = draw_slam_building(p, seed)
    h, w = pixels.shape
    header = f"P5\n# lad SLAM-like building, seed {seed}, {p.resolution:g} m/pixel\n{w} {h}\n255\n"
    (out / f"{name}.pgm").write_bytes(header.encode("ascii") + pixels.tobytes())
    yaml_path = out / f"{name}.yaml"
    yaml_path.write_text(
        f"image: {name}.pgm\nmode: trinary\nresolution: {p.resolution:g}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        f"occupied_thresh: {NAV2_OCCUPIED_THRESH}\nfree_thresh: {NAV2_FREE_THRESH}\n", encoding="utf-8")
    return yaml_path
