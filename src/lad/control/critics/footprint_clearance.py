"""``footprint_clearance`` in [0, 1]: how close the footprint comes to obstacles along the rollout.

The rollout scores each pose (:func:`footprint_clearance_cost`) against the distance field while it checks
admissibility (:func:`lad.control.rollout.arc_rollout`), and this critic reads the mean. DWB takes the worst
pose, which cannot tell a rollout moving away from a wall from one staying beside it, so it never draws the
wheelchair away from one. Turning on the spot it is 0: near obstacles it would outweigh the small turn one
period adds and stall the turn; admissibility keeps the turn safe.
"""

from __future__ import annotations

import numba as nb

from lad.control.critics.base import Critic, register_critic


@nb.njit(cache=True, inline="always")
def footprint_clearance_cost(clearance: float, margin: float, influence: float) -> float:
    """``footprint_clearance`` of one pose in [0, 1]: 1 at the margin, falling linearly to 0 at
    ``margin + influence`` [m] of the footprint's ``clearance``.

    The critic is the mean over the rollout's poses (DWB takes the worst pose, which cannot tell a rollout
    moving away from a wall from one staying beside it, so it never draws the wheelchair away from one). A
    rollout whose clearance falls below the margin never reaches the critics: it is inadmissible.
    """
    excess = clearance - margin
    if excess >= influence:
        return 0.0
    return 1.0 - max(excess, 0.0) / influence


@nb.njit(cache=True, inline="always")
def footprint_clearance(rollout, params):
    """The mean per-pose cost in [0, 1]; 0 turning on the spot."""
    if rollout.on_the_spot:
        return 0.0
    return rollout.clearance_cost


CRITIC = register_critic(Critic("footprint_clearance", footprint_clearance, default_weight=0.5))
