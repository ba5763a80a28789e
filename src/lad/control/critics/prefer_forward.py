"""``prefer_forward`` in [0, 1]: the reverse speed as a fraction of the largest one (0 going forward)."""

from __future__ import annotations

from typing import NamedTuple

import numba as nb

from lad.control.critics.base import Critic, register_critic


class PreferForwardParams(NamedTuple):
    """What ``prefer_forward`` reads."""

    max_reverse_speed: float  # [m/s] the largest reverse speed (DriveLimits.max_reverse_speed)


@nb.njit(cache=True, inline="always")
def prefer_forward(rollout, params):
    """The reverse fraction of the largest reverse speed."""
    v, max_reverse_speed = rollout.v, params.max_reverse_speed
    if v >= 0.0 or max_reverse_speed <= 0.0:
        return 0.0
    return -v / max_reverse_speed


CRITIC = register_critic(Critic(
    "prefer_forward", prefer_forward, PreferForwardParams,
    lambda config, limits: PreferForwardParams(max_reverse_speed=limits.max_reverse_speed), default_weight=2.0))
