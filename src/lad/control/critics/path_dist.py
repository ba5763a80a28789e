"""``path_dist`` [m]: how far the rollout is from the path: the mean over its middle and last poses.

DWB scores the last pose only, which lets an arc cut a corner as long as it ends on the path; for a wheelchair
driven from its rear axle, whose front swings wide, the middle pose keeps the arc close.
"""

from __future__ import annotations

import numba as nb

from lad.control.critics.base import Critic, register_critic


@nb.njit(cache=True, inline="always")
def path_dist(rollout, params):
    """The mean distance [m] of the middle and last poses from the local path; 0 turning on the spot."""
    if rollout.on_the_spot:
        return 0.0
    return 0.5 * (rollout.mid_lateral + rollout.lateral)


CRITIC = register_critic(Critic("path_dist", path_dist, default_weight=1.0))
