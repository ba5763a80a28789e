"""The assistant's map, built only from what the robot senses (thesis §3.2.2): a log-odds occupancy grid that
each merged scan updates at the wheelchair's localised pose, as a SLAM front end's mapper does.

Every valid reading marks the cells its ray crosses as free and the cell it ends in as occupied; a reading with
no return (``+inf``) marks free space out to the shortest scanner's range (every scanner of the rig saw at
least that far), an invalid one (``nan``) nothing. The grid covers the course's extent at the course grid's
resolution, so its picture lines up with a localisation map of the same course.
"""

from __future__ import annotations

import io
import math

import numba as nb
import numpy as np

L_FREE = -0.4  # log-odds added to a cell a ray passes through
L_OCCUPIED = 0.85  # log-odds added to the cell a ray ends in
L_LIMIT = 5.0  # log-odds are clamped to [-L_LIMIT, L_LIMIT], so the map can change its mind
UNKNOWN, FREE, OCCUPIED = 205, 254, 0  # map_server's grey levels, as RViz shows a map


@nb.njit(cache=True)
def integrate_scan(logodds, origin_x, origin_y, resolution, x, y, yaw, ranges, angles, free_range,
                   l_free, l_occupied, limit):
    """Add one scan to ``logodds`` ``(H, W)`` in place (row 0 at ``origin_y``, column 0 at ``origin_x``).

    Args:
        x, y, yaw: [m, m, rad] the scan's origin (base_link) in the map frame.
        ranges: ``(C,)`` [m] readings (REP 117: ``inf`` no return, ``nan`` invalid).
        angles: ``(C,)`` [rad] each channel's direction in base_link.
        free_range: [m] how far a no-return reading is taken as free.

    Returns:
        The number of cells changed.
    """
    h, w = logodds.shape
    step = 0.5 * resolution
    changed = 0
    for k in range(ranges.shape[0]):
        r = ranges[k]
        if math.isnan(r):
            continue
        hit = math.isfinite(r)
        if not hit:
            r = free_range
        c, s = math.cos(yaw + angles[k]), math.sin(yaw + angles[k])
        end_j = int(math.floor((x + r * c - origin_x) / resolution))
        end_i = int(math.floor((y + r * s - origin_y) / resolution))
        last_i, last_j = -1, -1
        for n in range(int(r / step)):
            t = n * step
            i = int(math.floor((y + t * s - origin_y) / resolution))
            j = int(math.floor((x + t * c - origin_x) / resolution))
            if i == last_i and j == last_j:
                continue
            if (hit and i == end_i and j == end_j) or i < 0 or j < 0 or i >= h or j >= w:
                break
            last_i, last_j = i, j
            logodds[i, j] = max(-limit, logodds[i, j] + l_free)
            changed += 1
        if hit and 0 <= end_i < h and 0 <= end_j < w:
            logodds[end_i, end_j] = min(limit, logodds[end_i, end_j] + l_occupied)
            changed += 1
    return changed


class ScanMap:
    """A map built from scans over a fixed extent.

    Args:
        origin: ``(x, y)`` [m] of the grid's lower-left corner in the map frame.
        shape: ``(H, W)`` cells.
        resolution: [m] per cell.
        free_range: [m] free space assumed along a no-return reading.
        channels: C, the merged scan's channels (channel k at ``2πk/C`` in base_link).
    """

    def __init__(self, origin: tuple[float, float], shape: tuple[int, int], resolution: float, *,
                 free_range: float, channels: int = 720):
        self.origin = (float(origin[0]), float(origin[1]))
        self.resolution = float(resolution)
        self.free_range = float(free_range)
        self.logodds = np.zeros(shape, dtype=np.float64)  # (H, W)
        self.angles = 2 * np.pi * np.arange(channels) / channels
        self.version = 0  # increases whenever a scan changed a cell

    @classmethod
    def for_course(cls, course, *, free_range: float) -> ScanMap:
        """An empty map over ``course``'s grid extent and resolution."""
        grid = course.grid
        return cls((grid.origin.x, grid.origin.y), grid.occupancy.shape, grid.resolution, free_range=free_range)

    def add(self, pose: np.ndarray, scan: np.ndarray) -> int:
        """Integrate one merged scan ``(C,)`` [m] taken at ``pose`` ``(3,)`` [m, m, rad]; returns cells changed."""
        changed = integrate_scan(self.logodds, self.origin[0], self.origin[1], self.resolution, float(pose[0]),
                                 float(pose[1]), float(pose[2]), np.asarray(scan, dtype=np.float64), self.angles,
                                 self.free_range, L_FREE, L_OCCUPIED, L_LIMIT)
        if changed:
            self.version += 1
        return changed

    def grey(self) -> np.ndarray:
        """The map as map_server grey levels ``(H, W)`` uint8, row 0 at the bottom: unknown 205, free 254,
        occupied 0, shades between by occupancy probability."""
        p = 1.0 / (1.0 + np.exp(-self.logodds))
        grey = np.rint(254.0 * (1.0 - p)).astype(np.uint8)
        grey[np.abs(self.logodds) < 1e-9] = UNKNOWN
        return grey


def grey_png(grey: np.ndarray) -> bytes:
    """A grey-level map ``(H, W)`` (row 0 at the bottom) as PNG bytes with north up (row 0 of the picture at
    the top)."""
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(grey[::-1])).save(buffer, format="PNG", compress_level=1)
    return buffer.getvalue()


def occupancy_grey(occupancy: np.ndarray) -> np.ndarray:
    """A course grid's occupancy (0 free, 100 occupied, -1 unknown) as grey levels ``(H, W)`` uint8."""
    grey = np.full(occupancy.shape, FREE, dtype=np.uint8)
    grey[occupancy >= 50] = OCCUPIED
    grey[occupancy < 0] = UNKNOWN
    return grey
