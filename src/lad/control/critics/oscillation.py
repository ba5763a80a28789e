"""``oscillation`` in {0, 1, 2}: one for each axis whose direction the sample reverses from the current one.

DWB's Oscillation critic keeps a history; this one is pure, comparing with the measured velocity only.
"""

from __future__ import annotations

import numba as nb

from lad.control.critics.base import Critic, register_critic

#: Below these speeds a velocity has no direction the critic could see flip.
OSCILLATION_LINEAR_DEADBAND = 0.02  # [m/s]
OSCILLATION_ANGULAR_DEADBAND = 0.05  # [rad/s]


@nb.njit(cache=True, inline="always")
def oscillation(rollout, params):
    """How many axes the sample reverses."""
    v, w, v_now, w_now = rollout.v, rollout.w, rollout.v_now, rollout.w_now
    cost = 0.0
    if (v * v_now < 0.0 and abs(v) > OSCILLATION_LINEAR_DEADBAND
            and abs(v_now) > OSCILLATION_LINEAR_DEADBAND):
        cost += 1.0
    if (w * w_now < 0.0 and abs(w) > OSCILLATION_ANGULAR_DEADBAND
            and abs(w_now) > OSCILLATION_ANGULAR_DEADBAND):
        cost += 1.0
    return cost


CRITIC = register_critic(Critic("oscillation", oscillation, default_weight=0.3))
