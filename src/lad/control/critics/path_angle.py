"""``path_angle`` [rad]: angle between the last pose's heading and the direction to the point of the path
``path_angle_lookahead`` ahead of the pose's projection.

The forward-point critics see a heading error only through ``forward_point_distance * angle``, too weak to
turn a long wheelchair on the spot at a corner against the clearance cost of doing so; this one gives the
rollouts that face the path ahead a gradient in radians (MPPI's PathAngle critic, without a threshold).
"""

from __future__ import annotations

import math

import numba as nb

from lad.control.critics.base import Critic, register_critic


@nb.njit(cache=True, inline="always")
def path_angle(rollout, params):
    """[rad] heading error towards the path ahead; 0 turning on the spot or within 1 cm of that point."""
    if rollout.on_the_spot or not rollout.forward_known:
        return 0.0
    dx, dy = rollout.ahead_x - rollout.x, rollout.ahead_y - rollout.y
    if dx * dx + dy * dy < 1e-4:
        return 0.0
    c, s = rollout.cos, rollout.sin
    return abs(math.atan2(c * dy - s * dx, c * dx + s * dy))


CRITIC = register_critic(Critic("path_angle", path_angle, default_weight=0.0, uses_forward_point=True))
