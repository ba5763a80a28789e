"""The obstacle model the rollouts and the ``footprint_clearance`` critic share: the footprint's covering circles
and the grid's distance field (built once per controller, looked up at every rollout pose)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np


def cover_footprint(footprint: np.ndarray, max_excess: float = 0.02, rows: int = 2) -> np.ndarray:
    """Circles ``(n, 3)`` rows ``[x, y, radius]`` [m] in base_link whose union contains the footprint.

    The footprint's bounding box is cut into ``rows`` strips along its long axis and each strip into equal
    slices, one circle per slice (its radius the slice's half-diagonal), so the union contains the box and
    hence the polygon. The slice count is the smallest whose circles overhang the box's long sides by at most
    ``max_excess`` [m] (the footprint looks that much wider). Two rows keep the circles small, so they also
    overhang the box's ends by less (ARTA: 0.10 m instead of 0.25 m with one row), which matters when turning
    on the spot beside a wall: one row makes the front reach 1.05 m from the axle instead of 0.87 m.
    """
    footprint = np.asarray(footprint, dtype=np.float64).reshape(-1, 2)
    lo, hi = footprint.min(axis=0), footprint.max(axis=0)
    size = hi - lo
    axis = 0 if size[0] >= size[1] else 1
    length, strip = size[axis], size[1 - axis] / rows
    n = 1
    while math.hypot(0.5 * length / n, 0.5 * strip) - 0.5 * strip > max_excess and n < 64:
        n += 1
    radius = math.hypot(0.5 * length / n, 0.5 * strip)
    along = lo[axis] + (np.arange(n) + 0.5) * length / n
    across = lo[1 - axis] + (np.arange(rows) + 0.5) * strip
    circles = np.empty((n * rows, 3))
    circles[:, axis] = np.repeat(along, rows)
    circles[:, 1 - axis] = np.tile(across, n)
    circles[:, 2] = radius
    return circles


@nb.njit(cache=True, inline="always")
def field_at(field: np.ndarray, gx: float, gy: float, inv_resolution: float) -> float:
    """Bilinear distance-field value [m] at grid-frame point ``(gx, gy)`` [m]; 0 off the grid (an obstacle).

    The field is sampled at cell centres; within one cell-centre spacing of the border the point counts as
    off the grid (the border cells' neighbours beyond it are obstacles anyway).
    """
    u = gx * inv_resolution - 0.5  # cell-centre coordinates
    v = gy * inv_resolution - 0.5
    if not (u >= 0.0 and v >= 0.0):  # also catches nan
        return 0.0
    i, j = int(v), int(u)
    if i >= field.shape[0] - 1 or j >= field.shape[1] - 1:
        return 0.0
    fu, fv = u - j, v - i
    low = field[i, j] + fu * (field[i, j + 1] - field[i, j])
    high = field[i + 1, j] + fu * (field[i + 1, j + 1] - field[i + 1, j])
    return low + fv * (high - low)


@nb.njit(cache=True, inline="always")
def footprint_clearance_at(field, inv_resolution, boundary_offset, circles, x, y, c, s):
    """Clearance [m] of the footprint at grid-frame pose ``(x, y)`` with heading ``(cos, sin) = (c, s)``.

    The smallest ``field - boundary_offset - radius`` over the covering circles: the obstacle's boundary lies
    up to ``boundary_offset`` [m] before the centre of its nearest occupied cell. Negative means touching.
    """
    best = np.inf
    for i in range(circles.shape[0]):
        cx = x + c * circles[i, 0] - s * circles[i, 1]
        cy = y + s * circles[i, 0] + c * circles[i, 1]
        d = field_at(field, cx, cy, inv_resolution) - boundary_offset - circles[i, 2]
        if d < best:
            best = d
    return best
