"""Exact predicates on segments (numba): orientation and whether two segments meet.

Shared by the collision checks (:mod:`lad.sim.collision`) and the tracer's simplification
(:mod:`lad.world.outline`), so both decide "touching" by the same arithmetic.
"""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True, inline="always")
def orient(ax, ay, bx, by, cx, cy):
    """Twice the signed area of triangle abc: > 0 when c is left of a→b."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@nb.njit(cache=True, inline="always")
def _within_box(ax, ay, bx, by, px, py):
    """True when p lies in the bounding box of segment ab (p assumed collinear with it)."""
    return min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


@nb.njit(cache=True)
def segments_touch(ax, ay, bx, by, cx, cy, dx, dy) -> bool:
    """True when segment ab meets segment cd, touching and collinear overlap included."""
    o1 = orient(cx, cy, dx, dy, ax, ay)
    o2 = orient(cx, cy, dx, dy, bx, by)
    o3 = orient(ax, ay, bx, by, cx, cy)
    o4 = orient(ax, ay, bx, by, dx, dy)
    if ((o1 > 0.0 and o2 < 0.0) or (o1 < 0.0 and o2 > 0.0)) and \
            ((o3 > 0.0 and o4 < 0.0) or (o3 < 0.0 and o4 > 0.0)):
        return True
    if o1 == 0.0 and _within_box(cx, cy, dx, dy, ax, ay):
        return True
    if o2 == 0.0 and _within_box(cx, cy, dx, dy, bx, by):
        return True
    if o3 == 0.0 and _within_box(ax, ay, bx, by, cx, cy):
        return True
    if o4 == 0.0 and _within_box(ax, ay, bx, by, dx, dy):
        return True
    return False
