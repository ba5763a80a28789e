"""``prefer_forward`` in [0, 1]: the reverse speed as a fraction of the largest one (0 going forward)."""

from __future__ import annotations

import numba as nb

from lad.control.critics.base import Critic, register_critic


@nb.njit(cache=True, inline="always")
def prefer_forward(rollout, params):
    """The reverse fraction; ``params = (max_reverse_speed [m/s],)``."""
    v, max_reverse_speed = rollout.v, params[0]
    if v >= 0.0 or max_reverse_speed <= 0.0:
        return 0.0
    return -v / max_reverse_speed


CRITIC = register_critic(Critic("prefer_forward", prefer_forward, params=lambda config, limits: (
    limits.max_reverse_speed,), default_weight=2.0))
