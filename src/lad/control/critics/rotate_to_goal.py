"""``rotate_to_goal`` [rad]: heading error where a turn on the spot would stop.

Scored only while turning on the spot: within ``rotate_to_goal_distance`` of the goal's position (the target
is the goal's heading) or facing more than ``rotate_to_path_angle`` away from the path ahead (the target is the
direction to it). Aiming the *stopping* heading at the target turns as fast as the acceleration limit allows
without overshooting. With a chosen way round (``turn``, see :func:`lad.control.rollout.choose_turn`) it is
what is left of that turn (turning the other way adds to it).
"""

from __future__ import annotations

import numba as nb

from lad.control.critics.base import Critic, register_critic
from lad.core.kinematics import wrap_angle


@nb.njit(cache=True, inline="always")
def rotate_to_goal(rollout, params):
    """[rad] of turn left where the sample's turn on the spot stops; 0 following the path."""
    if not rollout.on_the_spot:
        return 0.0
    if rollout.turn == 0.0:
        return abs(wrap_angle(rollout.stop_yaw - rollout.target_yaw))
    return abs(rollout.turn - (wrap_angle(rollout.stop_yaw - rollout.yaw0)))


CRITIC = register_critic(Critic("rotate_to_goal", rotate_to_goal, default_weight=1.0))
