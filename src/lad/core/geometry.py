"""Planar geometry on plain arrays.

Conventions: a point is ``(2,)``; a pose is ``[x, y, yaw]``; a polygon is ``(M, 2)`` vertices without the
closing repeat; a set of segments is ``(N, 4)`` rows ``[x0, y0, x1, y1]``. Obstacle outlines are oriented so
that the obstacle lies on the *left* of each segment (counter-clockwise around solid regions, clockwise around
holes), which lets the lidar skip segments seen from behind.
"""

from __future__ import annotations

import numpy as np

from lad.core.kinematics import wrap_angle


def rotation(yaw: float) -> np.ndarray:
    """2-D rotation matrix for ``yaw`` [rad], shape (2, 2)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s], [s, c]])


def transform_points(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Points ``(N, 2)`` given in the frame of ``pose`` expressed in the parent frame, ``(N, 2)``."""
    points = np.asarray(points, dtype=np.float64)
    return points @ rotation(pose[2]).T + np.asarray(pose[:2], dtype=np.float64)


def compose(parent: np.ndarray, child: np.ndarray) -> np.ndarray:
    """Pose of ``child`` (given in ``parent``'s frame) in the frame ``parent`` is given in. Shapes (3,)."""
    c, s = np.cos(parent[2]), np.sin(parent[2])
    return np.array([parent[0] + c * child[0] - s * child[1],
                     parent[1] + s * child[0] + c * child[1],
                     float(wrap_angle(parent[2] + child[2]))])


def polygon_area(polygon: np.ndarray) -> float:
    """Signed area [m²] of a polygon ``(M, 2)``: positive when counter-clockwise."""
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def polygon_segments(polygon: np.ndarray) -> np.ndarray:
    """The closed outline of a polygon ``(M, 2)`` as segments ``(M, 4)``, in vertex order."""
    polygon = np.asarray(polygon, dtype=np.float64)
    return np.hstack([polygon, np.roll(polygon, -1, axis=0)])


def solid_outline(polygon: np.ndarray) -> np.ndarray:
    """Segments ``(M, 4)`` of a solid obstacle, oriented counter-clockwise (obstacle on the left)."""
    polygon = np.asarray(polygon, dtype=np.float64)
    if polygon_area(polygon) < 0:
        polygon = polygon[::-1]
    return polygon_segments(polygon)


def rectangle(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    """Axis-aligned rectangle with corners ``(x0, y0)``–``(x1, y1)``, counter-clockwise ``(4, 2)``."""
    xa, xb = min(x0, x1), max(x0, x1)
    ya, yb = min(y0, y1), max(y0, y1)
    return np.array([[xa, ya], [xb, ya], [xb, yb], [xa, yb]], dtype=np.float64)


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Even-odd test of points ``(N, 2)`` against a polygon ``(M, 2)``; boolean ``(N,)``."""
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    px, py = points[:, 0:1], points[:, 1:2]
    x0, y0 = polygon[:, 0], polygon[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    straddles = (y0 > py) != (y1 > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
    return np.count_nonzero(straddles & (px < x_cross), axis=1) % 2 == 1


def point_segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Euclidean distance [m] from each point ``(N, 2)`` to each segment ``(S, 4)``, shape ``(N, S)``."""
    points = np.atleast_2d(np.asarray(points, dtype=np.float64))
    a = segments[None, :, 0:2]
    e = segments[None, :, 2:4] - a
    w = points[:, None, :] - a
    ee = np.einsum("nsk,nsk->ns", e, e)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(ee > 0, np.einsum("nsk,nsk->ns", w, e) / ee, 0.0)
    t = np.clip(t, 0.0, 1.0)
    return np.linalg.norm(w - t[..., None] * e, axis=2)


def circumscribed_radius(polygon: np.ndarray) -> float:
    """[m] radius of the smallest origin-centred circle containing the polygon (its farthest vertex)."""
    return float(np.max(np.hypot(polygon[:, 0], polygon[:, 1])))


def inscribed_radius(polygon: np.ndarray) -> float:
    """[m] distance from the origin to the polygon's nearest edge (origin assumed inside)."""
    return float(np.min(point_segment_distance(np.zeros((1, 2)), polygon_segments(polygon))))
