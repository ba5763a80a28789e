"""``goal_align`` [m]: ``goal_dist`` of the point ``forward_point_distance`` ahead of the last pose, whose claim
is the rollout's travelled distance plus the forward distance. It rewards ending *facing* along the path towards
the goal (DWB's GoalAlign). Off by default, as ``path_align``.
"""

from __future__ import annotations

import numba as nb

from lad.control.critics.base import Critic, register_critic


@nb.njit(cache=True, inline="always")
def goal_align(rollout, params):
    """[m] to go from the forward point; 0 turning on the spot."""
    if rollout.on_the_spot or not rollout.forward_known:
        return 0.0
    return rollout.goal_arc - min(rollout.forward_arc, rollout.forward_travelled) + rollout.forward_lateral


CRITIC = register_critic(Critic("goal_align", goal_align, default_weight=0.0, uses_forward_point=True))
