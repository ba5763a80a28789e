"""``path_align`` [m]: how far a point ``forward_point_distance`` ahead of the last pose is from the path.

With ``path_dist`` it penalises ending on the path but heading away from it (DWB's PathAlign). Off by default:
it pulls a wheelchair driven from its rear axle round a corner early (see :mod:`lad.control.dwa`).
"""

from __future__ import annotations

import numba as nb

from lad.control.critics.base import Critic, register_critic


@nb.njit(cache=True, inline="always")
def path_align(rollout, params):
    """The forward point's distance [m] from the local path; 0 turning on the spot."""
    if rollout.on_the_spot or not rollout.forward_known:
        return 0.0
    return rollout.forward_lateral


CRITIC = register_critic(Critic("path_align", path_align, default_weight=0.0, uses_forward_point=True))
