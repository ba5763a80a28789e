"""A map in the style of nav2_bringup's SLAM maps, made here: PGM + map_server YAML, grey unknown, ragged walls.

SLAM maps differ from a floor plan in three ways that matter to goal placement and drawing, and this map has
all three:

- **Unknown space** in map_saver's grey 205: everything outside the building and the inside of thick walls and
  furniture (a scanner sees surfaces only). The YAML carries nav2_bringup's thresholds (``free_thresh: 0.25``,
  ``occupied_thresh: 0.65``), under which map_server reads grey 205 (occupancy probability 0.196) as *free*:
  the unknown outside becomes free space that no one can drive to.
- **Ragged, noisy walls**: each wall surface is one to three cells thick, black to dark grey (still above the
  occupied threshold).
- **Noisy free space**: light grey speckle below the free threshold, and a few small unexplored grey pockets
  along the walls.

The building is one of the procedural generators' layouts (:func:`lad.world.generator.generate`), so the map
is a pure function of ``(kind, seed, resolution)``: tests and the README's tour regenerate it instead of
fetching a file.

Example:
    >>> path = write_slam_example("out/maps", seed=0)  # doctest: +SKIP
    >>> path.name  # doctest: +SKIP
    'slam-example.yaml'
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import ndimage

from lad.core.errors import ConfigError
from lad.world.grid import FREE, OCCUPIED, OccupancyGrid
from lad.world.mapserver import UNKNOWN_PIXEL

NAV2_FREE_THRESH = 0.25  # nav2_bringup's maps (and map_saver's default)
NAV2_OCCUPIED_THRESH = 0.65


def slam_example_pixels(grid: OccupancyGrid, rng: np.random.Generator) -> np.ndarray:
    """The grey image ``(H, W)`` uint8 of a SLAM scan of ``grid`` (grid row 0 at the bottom, as the grid).

    Occupied cells seen from free space (within one to three cells of it, varying along the wall) are black to
    dark grey; unseen occupied cells and unknown cells are grey 205; free cells are 254 with light speckle.
    """
    free = grid.occupancy == FREE
    occupied = grid.occupancy == OCCUPIED
    to_free = ndimage.distance_transform_cdt(~free, metric="chessboard")  # (H, W) cells to the nearest free cell
    depth = 1 + (ndimage.uniform_filter(rng.random(grid.shape), size=9) > 0.5) + (rng.random(grid.shape) < 0.15)
    seen = occupied & (to_free <= depth)
    pixels = np.full(grid.shape, UNKNOWN_PIXEL, dtype=np.uint8)
    pixels[seen] = rng.integers(0, 70, size=int(seen.sum()))  # p = 1 - v/255 > 0.72 > occupied_thresh
    speckle = rng.integers(236, 255, size=int(free.sum()))  # p < 0.075 < free_thresh
    pixels[free] = np.where(rng.random(int(free.sum())) < 0.3, speckle, 254)
    near_wall = free & (ndimage.distance_transform_cdt(free, metric="chessboard") <= 3)
    seeds = near_wall & (rng.random(grid.shape) < 0.002)
    pockets = ndimage.binary_dilation(seeds, iterations=2) & free
    pixels[pockets] = UNKNOWN_PIXEL
    return pixels


def write_slam_example(directory, *, seed: int = 0, kind: str = "apartment", resolution: float = 0.05,
                       name: str = "slam-example") -> Path:
    """Write ``NAME.pgm`` and ``NAME.yaml`` (a bare map_server map) of a generated building into ``directory``.

    Args:
        directory: where to write (created if missing).
        seed: the building's and the noise's seed.
        kind: the building's generator (``lad world generate --help`` lists them).
        resolution: [m / pixel].
        name: the files' stem.

    Returns:
        The YAML file's path (``lad world show|check|goals`` take it as it is).
    """
    from lad.world.generator import generate

    if not resolution > 0:
        raise ConfigError("write_slam_example", "resolution", resolution, "a positive cell size in metres")
    layout = generate(kind, seed, source=f"slam example ({kind}, seed {seed})")
    segments = layout.segments
    margin = 1.0  # [m] of unknown around the building, as a scan's map has
    bounds = (segments[:, [0, 2]].min() - margin, segments[:, [1, 3]].min() - margin,
              segments[:, [0, 2]].max() + margin, segments[:, [1, 3]].max() + margin)
    grid = OccupancyGrid.from_segments(segments, resolution, bounds=bounds, unknown_outside=True)
    pixels = slam_example_pixels(grid, np.random.default_rng([seed, 0x51A3]))
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    image = directory / f"{name}.pgm"
    h, w = pixels.shape
    image.write_bytes(f"P5\n# lad slam example: {kind}, seed {seed}\n{w} {h}\n255\n".encode() +
                      np.ascontiguousarray(pixels[::-1]).tobytes())  # image row 0 is the map's top
    o = grid.origin
    yaml_path = directory / f"{name}.yaml"
    yaml_path.write_text(f"image: {image.name}\nmode: trinary\nresolution: {resolution:g}\n"
                         f"origin: [{o.x:.3f}, {o.y:.3f}, 0.0]\nnegate: 0\n"
                         f"occupied_thresh: {NAV2_OCCUPIED_THRESH}\nfree_thresh: {NAV2_FREE_THRESH}\n",
                         encoding="utf-8")
    return yaml_path
