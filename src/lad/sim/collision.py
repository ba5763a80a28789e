"""Exact collision between a wheelchair's footprint and the obstacle segments of a course.

The footprint is a simple polygon ``(M, 2)`` in base_link; a pose ``[x, y, yaw]`` places it in the map frame.
It *hits* a set of segments ``(N, 4)`` when any footprint edge meets a segment (touching counts as contact)
or when a segment lies inside the footprint (an endpoint strictly inside it). Both tests use the same
orientation predicate, so a pose is either in contact or not, with no tolerance band.

A broad phase skips every segment whose bounding box is farther from the pose than the footprint's
circumscribed radius: the footprint never leaves that circle, whatever its yaw.

The ``*_placed`` kernels work on a footprint already moved to the map frame (two coordinate arrays ``(M,)``)
and on a subset of segment indices; the dynamics use them on the few segments near a wheelchair.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from lad.core.intersect import orient as _orient
from lad.core.intersect import segments_touch

#: [m] added to the circumscribed radius in broad phases: a placed vertex can land a rounding error
#: farther from the centre than the radius computed in base_link, and must not be skipped.
BROAD_PHASE_MARGIN = 1e-9


@nb.njit(cache=True, inline="always")
def point_segment_distance_one(px, py, ax, ay, bx, by):
    """[m] Euclidean distance from point p to segment ab (a degenerate segment is a point)."""
    ex = bx - ax
    ey = by - ay
    wx = px - ax
    wy = py - ay
    ee = ex * ex + ey * ey
    t = 0.0
    if ee > 0.0:
        t = (wx * ex + wy * ey) / ee
        t = min(1.0, max(0.0, t))
    dx = wx - t * ex
    dy = wy - t * ey
    return np.sqrt(dx * dx + dy * dy)


@nb.njit(cache=True, inline="always")
def _box_distance(px, py, x0, y0, x1, y1):
    """[m] distance from point p to the axis-aligned bounding box of segment (x0, y0)-(x1, y1)."""
    dx = max(min(x0, x1) - px, 0.0, px - max(x0, x1))
    dy = max(min(y0, y1) - py, 0.0, py - max(y0, y1))
    return np.sqrt(dx * dx + dy * dy)


@nb.njit(cache=True, inline="always")
def _inside_placed(fx, fy, px, py) -> bool:
    """Crossing-number test: is point p inside the placed footprint (points on the outline: either way).

    Which side of an edge p is on comes from the same orientation predicate as the edge test, not from an
    intersection abscissa, so the two tests never contradict each other for points a hair off the outline.
    """
    m = fx.shape[0]
    inside = False
    j = m - 1
    for i in range(m):
        ay = fy[j]
        by = fy[i]
        if (ay > py) != (by > py):
            # Upward edge: the crossing is right of p when p is left of the edge; downward: the reverse.
            if (by > ay) == (_orient(fx[j], ay, fx[i], by, px, py) > 0.0):
                inside = not inside
        j = i
    return inside


@nb.njit(cache=True)
def circumscribed_radius_of(footprint) -> float:
    """[m] distance from the origin to the farthest footprint vertex; footprint ``(M, 2)``."""
    r2 = 0.0
    for i in range(footprint.shape[0]):
        r2 = max(r2, footprint[i, 0] ** 2 + footprint[i, 1] ** 2)
    return np.sqrt(r2)


@nb.njit(cache=True)
def place_footprint(footprint, x, y, yaw, fx, fy) -> None:
    """Write the footprint ``(M, 2)`` placed at pose ``(x, y, yaw)`` into ``fx``, ``fy``, in place."""
    c = np.cos(yaw)
    s = np.sin(yaw)
    for i in range(footprint.shape[0]):
        px = footprint[i, 0]
        py = footprint[i, 1]
        fx[i] = x + c * px - s * py
        fy[i] = y + s * px + c * py


@nb.njit(cache=True)
def segment_hits_placed(fx, fy, sx0, sy0, sx1, sy1) -> bool:
    """True when one segment touches or lies inside the placed footprint ``fx, fy (M,)``."""
    m = fx.shape[0]
    j = m - 1
    for i in range(m):
        if segments_touch(fx[j], fy[j], fx[i], fy[i], sx0, sy0, sx1, sy1):
            return True
        j = i
    # No edge crossing: the segment is entirely inside or entirely outside; one endpoint decides.
    return _inside_placed(fx, fy, sx0, sy0)


@nb.njit(cache=True)
def hits_placed(fx, fy, segments, index, count) -> bool:
    """True when the placed footprint hits any of ``segments[index[:count]]``."""
    for k in range(count):
        n = index[k]
        if segment_hits_placed(fx, fy, segments[n, 0], segments[n, 1], segments[n, 2], segments[n, 3]):
            return True
    return False


@nb.njit(cache=True)
def _segment_distance_placed(fx, fy, sx0, sy0, sx1, sy1) -> float:
    """[m] distance between the placed footprint (as a solid) and one segment; 0 when they touch."""
    if segment_hits_placed(fx, fy, sx0, sy0, sx1, sy1):
        return 0.0
    best = np.inf
    m = fx.shape[0]
    j = m - 1
    for i in range(m):
        # Two disjoint segments are closest at an endpoint of one of them.
        best = min(best, point_segment_distance_one(fx[i], fy[i], sx0, sy0, sx1, sy1))
        best = min(best, point_segment_distance_one(sx0, sy0, fx[j], fy[j], fx[i], fy[i]))
        best = min(best, point_segment_distance_one(sx1, sy1, fx[j], fy[j], fx[i], fy[i]))
        j = i
    return best


@nb.njit(cache=True)
def distance_placed(fx, fy, segments, index, count) -> float:
    """[m] distance from the placed footprint to the nearest of ``segments[index[:count]]`` (inf if none)."""
    best = np.inf
    for k in range(count):
        n = index[k]
        best = min(best, _segment_distance_placed(fx, fy, segments[n, 0], segments[n, 1],
                                                  segments[n, 2], segments[n, 3]))
        if best == 0.0:
            break
    return best


@nb.njit(cache=True)
def near_segments(segments, x, y, reach, index) -> int:
    """Write into ``index`` the segments whose bounding box is within ``reach`` [m] of (x, y); the count.

    A cheap, conservative broad phase (no division or square root per segment).
    """
    count = 0
    reach2 = reach * reach
    for n in range(segments.shape[0]):
        x0, y0, x1, y1 = segments[n, 0], segments[n, 1], segments[n, 2], segments[n, 3]
        dx = max(min(x0, x1) - x, 0.0, x - max(x0, x1))
        dy = max(min(y0, y1) - y, 0.0, y - max(y0, y1))
        if dx * dx + dy * dy <= reach2:
            index[count] = n
            count += 1
    return count


@nb.njit(cache=True)
def footprint_hits(footprint, pose, segments) -> bool:
    """True when the footprint placed at ``pose`` touches or overlaps any segment.

    Args:
        footprint: ``(M, 2)`` float64 polygon in base_link [m].
        pose: ``(3,)`` float64 ``[x, y, yaw]`` in the map frame [m, m, rad].
        segments: ``(N, 4)`` float64 ``[x0, y0, x1, y1]`` in the map frame [m].

    Example:
        >>> square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
        >>> bool(footprint_hits(square, np.zeros(3), np.array([[1.0, -5.0, 1.0, 5.0]])))
        True
    """
    m = footprint.shape[0]
    fx = np.empty(m)
    fy = np.empty(m)
    place_footprint(footprint, pose[0], pose[1], pose[2], fx, fy)
    radius = circumscribed_radius_of(footprint) + BROAD_PHASE_MARGIN
    for n in range(segments.shape[0]):
        if _box_distance(pose[0], pose[1], segments[n, 0], segments[n, 1], segments[n, 2],
                         segments[n, 3]) > radius:
            continue
        if segment_hits_placed(fx, fy, segments[n, 0], segments[n, 1], segments[n, 2], segments[n, 3]):
            return True
    return False


@nb.njit(cache=True)
def footprint_hits_batch(footprint, poses, segments):
    """:func:`footprint_hits` for many poses ``(B, 3)``; boolean ``(B,)``."""
    out = np.zeros(poses.shape[0], dtype=np.bool_)
    for b in range(poses.shape[0]):
        out[b] = footprint_hits(footprint, poses[b], segments)
    return out


@nb.njit(cache=True)
def min_distance(footprint, pose, segments) -> float:
    """[m] distance from the footprint placed at ``pose`` to the nearest segment; 0 in contact, inf if none.

    Shapes as in :func:`footprint_hits`. Segments that cannot beat the best distance found so far (their
    bounding box is farther than it plus the circumscribed radius) are skipped.
    """
    m = footprint.shape[0]
    fx = np.empty(m)
    fy = np.empty(m)
    place_footprint(footprint, pose[0], pose[1], pose[2], fx, fy)
    radius = circumscribed_radius_of(footprint) + BROAD_PHASE_MARGIN
    best = np.inf
    for n in range(segments.shape[0]):
        if _box_distance(pose[0], pose[1], segments[n, 0], segments[n, 1], segments[n, 2],
                         segments[n, 3]) - radius >= best:
            continue
        best = min(best, _segment_distance_placed(fx, fy, segments[n, 0], segments[n, 1],
                                                  segments[n, 2], segments[n, 3]))
        if best == 0.0:
            break
    return best
