"""What a DWA critic is: a numba function of one scored rollout and its own parameters, registered by name.

The controller's kernel (:func:`lad.control.rollout.dwa_batch`) fills one :class:`Rollout` per admissible
sample of the dynamic window and sums ``weight * score(rollout, params)`` over the critics; the cheapest sample
is commanded, and each critic's unweighted score for it is the debrief (``DWAResult.critic_costs``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numba as nb
import numpy as np
from numba import types

from lad.core.registry import Registry


class Rollout(NamedTuple):
    """One sample of the dynamic window, rolled out: everything a critic may score. Grid frame (distances and
    yaw differences are those of the map frame).

    A sample either turns on the spot (``on_the_spot``: only the velocities and the ``*_yaw`` / ``turn`` fields
    mean anything) or follows the path (the pose, path and clearance fields; ``stop_yaw`` is unused).
    """

    v: float  # [m/s] the sample's linear velocity
    w: float  # [rad/s] its angular velocity
    v_now: float  # [m/s] the measured linear velocity
    w_now: float  # [rad/s] the measured angular velocity
    on_the_spot: bool  # turning on the spot (to the path ahead or to the goal's heading)
    x: float  # [m] the last pose before any contact
    y: float  # [m]
    cos: float  # its heading's cosine
    sin: float  # and sine
    lateral: float  # [m] from the last pose to the local path
    mid_lateral: float  # [m] from the middle pose to the local path
    arc: float  # [m] along the local path of the last pose's nearest point
    travelled: float  # [m] driven up to the last pose
    goal_arc: float  # [m] along the local path of the goal (or of the lookahead's end)
    clearance_cost: float  # footprint_clearance's mean over the poses, in [0, 1]
    forward_known: bool  # the forward point's fields were computed (only when a critic using them is weighted)
    forward_arc: float  # [m] along the local path of the point forward_point_distance ahead of the last pose
    forward_lateral: float  # [m] from that point to the local path
    forward_travelled: float  # [m] travelled plus forward_point_distance: the progress that point may claim
    ahead_x: float  # [m] the local path's point path_angle_lookahead past the last pose's nearest point
    ahead_y: float  # [m]
    yaw0: float  # [rad] the current heading
    stop_yaw: float  # [rad] where a turn on the spot would stop
    target_yaw: float  # [rad] the heading the turn on the spot aims at
    turn: float  # [rad] the signed turn chosen to reach it (0: the short way, greedily)


#: The numba type of :class:`Rollout` and the signature every critic's score function has.
ROLLOUT_TYPE = nb.typeof(Rollout(*([0.0] * 4), False, *([0.0] * 10), False, *([0.0] * 9)))
SCORE_SIGNATURE = types.float64(ROLLOUT_TYPE, types.float64[::1])
SCORE_TYPE = types.FunctionType(SCORE_SIGNATURE)


@dataclass(frozen=True, eq=False)
class Critic:
    """One DWA critic: its name (the ``DWAConfig`` weight's name for the built-in ones), its score function and
    the parameters it reads.

    Args:
        name: registry name, e.g. ``"path_dist"``.
        score: ``score(rollout: Rollout, params: (P,) float64) -> float``, a numba function (``@nb.njit``):
            the cost of one rollout, lower is better, in the unit its docstring states.
        params: ``params(dwa_config, limits) -> tuple of floats``: the values ``score`` receives, from the
            controller's config and :class:`~lad.control.dwa.DriveLimits` (none by default).
        default_weight: the weight the built-in critics have in ``DWAConfig``.
        uses_forward_point: the score reads the ``forward_*`` / ``ahead_*`` fields, which the kernel computes
            only while such a critic has a non-zero weight.
    """

    name: str
    score: Callable
    params: Callable[..., tuple[float, ...]] = lambda config, limits: ()
    default_weight: float = 0.0
    uses_forward_point: bool = False

    def parameter_row(self, config, limits) -> tuple[float, ...]:
        """The floats :attr:`score` receives for a controller of ``config`` and ``limits``."""
        return tuple(float(p) for p in self.params(config, limits))

    def compiled(self):
        """The score compiled to :data:`SCORE_SIGNATURE`, as the kernel calls a critic registered beyond the
        built-in ones (through a function pointer)."""
        if "_compiled" not in self.__dict__:
            py_func = getattr(self.score, "py_func", self.score)
            object.__setattr__(self, "_compiled", nb.njit(SCORE_SIGNATURE)(py_func))
        return self.__dict__["_compiled"]


#: Every critic by name: the built-in ones (:data:`lad.control.critics.BUILT_IN`) and any registered later.
CRITIC_REGISTRY: Registry[Critic] = Registry("DWA critic")


def register_critic(critic: Critic) -> Critic:
    """Add ``critic`` to :data:`CRITIC_REGISTRY` (a name may be registered once) and return it.

    A critic registered beyond the built-in ones is switched on by giving it a weight in
    ``DWAConfig(critics={name: weight})``.
    """
    CRITIC_REGISTRY.register(critic.name, critic)
    return critic


@nb.njit(SCORE_SIGNATURE, cache=True)
def no_score(rollout, params):
    """Fills the kernel's tuple of registered critics when there is none (it is never called)."""
    return 0.0


def parameter_table(critics, config, limits) -> np.ndarray:
    """``(C, P)`` float64: row ``i`` holds ``critics[i]``'s parameters (padded with zeros)."""
    rows = [c.parameter_row(config, limits) for c in critics]
    table = np.zeros((len(rows), max([1, *map(len, rows)])))
    for i, row in enumerate(rows):
        table[i, :len(row)] = row
    return table
