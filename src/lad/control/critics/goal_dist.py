"""``goal_dist`` [m]: distance still to go from the last pose, to the path then along it to the goal.

The progress a rollout may claim is at most the distance it travelled: cutting a corner reaches farther along
the path than driving the same distance along it, and for a wheelchair steered from its rear axle a cut corner
is where its front meets the door frame. The goal is the path's end when it lies within the lookahead, else
the lookahead's end (the carrot). Past the goal (along the path's extension) the cost goes negative: a
constant-velocity rollout overshooting the goal is a fiction of its horizon, since the dynamic window caps the
speed at what can still stop at the goal; so the wheelchair keeps its speed until it must brake, instead of
slowing down as soon as its horizon reaches the goal.
"""

from __future__ import annotations

import numba as nb

from lad.control.critics.base import Critic, register_critic


@nb.njit(cache=True, inline="always")
def goal_dist(rollout, params):
    """[m] to go from the last pose; 0 turning on the spot."""
    if rollout.on_the_spot:
        return 0.0
    return rollout.goal_arc - min(rollout.arc, rollout.travelled) + rollout.lateral


CRITIC = register_critic(Critic("goal_dist", goal_dist, default_weight=3.0))
