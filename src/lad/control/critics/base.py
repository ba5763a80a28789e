"""What a DWA critic is: a numba function of one scored rollout and its own parameters, registered by name.

The controller's kernel (:func:`lad.control.rollout.dwa_batch`) fills one :class:`Rollout` per admissible
sample of the dynamic window and sums ``weight * score(rollout, params)`` over the critics; the cheapest sample
is commanded, and each critic's unweighted score for it is the debrief (``DWAResult.critic_costs``). Which
critics it sums, with which weights and parameters, is its :func:`critic_table`; :mod:`.scoring` turns the
table's type into the calls.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple, get_type_hints

import numpy as np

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

    @classmethod
    def from_row(cls, row) -> Rollout:
        """The rollout stored as the float row ``row (R,)`` (``DWAResult.rollouts[b]``, fields in order)."""
        return cls(*(bool(value) if name in _BOOL_FIELDS else float(value)
                     for name, value in zip(cls._fields, row, strict=True)))


_BOOL_FIELDS = frozenset(name for name, kind in get_type_hints(Rollout).items() if kind is bool)
#: How many floats a rollout takes as a row of ``DWAResult.rollouts``.
ROLLOUT_WIDTH = len(Rollout._fields)


class NoParams(NamedTuple):
    """The parameters of a critic that reads none."""


def _no_params(config, limits) -> NoParams:
    return NoParams()


@dataclass(frozen=True, eq=False)
class Critic:
    """One DWA critic: its name, its score function and the parameters it reads.

    Args:
        name: registry name, a Python identifier without ``__``, e.g. ``"path_dist"``; the ``DWAConfig`` weight
            of that name for the built-in ones, ``DWAConfig(critics={name: weight})`` for any other.
        score: ``score(rollout: Rollout, params) -> float``, a numba function (``@nb.njit``): the cost of one
            rollout, lower is better, in the unit its docstring states.
        params: the :class:`~typing.NamedTuple` of floats ``score`` receives (:class:`NoParams` by default).
        configure: ``configure(dwa_config, limits) -> params``: its values for a controller of that
            :class:`~lad.control.dwa.DWAConfig` and :class:`~lad.control.dwa.DriveLimits` (by default
            ``params()``, its fields' defaults).
        default_weight: the weight the built-in critics have in ``DWAConfig``.
        uses_forward_point: the score reads the ``forward_*`` / ``ahead_*`` fields, which the kernel computes
            for every sample only while such a critic has a non-zero weight (else for the chosen one only).
    """

    name: str
    score: Callable
    params: type = NoParams
    configure: Callable[[Any, Any], tuple] = _no_params
    default_weight: float = 0.0
    uses_forward_point: bool = False

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier() and "__" not in self.name):
            raise ValueError(f"DWA critic name {self.name!r}: use a Python identifier without '__', "
                             "e.g. 'fast_turns'")
        if not hasattr(self.score, "py_func"):
            raise TypeError(f"DWA critic {self.name!r}: score must be a numba function; decorate "
                            f"{getattr(self.score, '__name__', self.score)!r} with @nb.njit")
        if not (isinstance(self.params, type) and issubclass(self.params, tuple) and hasattr(self.params, "_fields")):
            raise TypeError(f"DWA critic {self.name!r}: params must be a NamedTuple class of floats, "
                            f"got {self.params!r}")
        if self.configure is _no_params and self.params is not NoParams:
            object.__setattr__(self, "configure", lambda config, limits: self.params())

    def parameters(self, config, limits) -> tuple:
        """The :attr:`params` record ``score`` receives for a controller of ``config`` and ``limits``."""
        values = self.configure(config, limits)
        if type(values) is not self.params:
            raise TypeError(f"DWA critic {self.name!r}: configure returned {type(values).__name__}, "
                            f"expected {self.params.__name__}")
        return values


#: Every critic by name: the built-in ones (:data:`lad.control.critics.BUILT_IN`) and any registered later.
CRITIC_REGISTRY: Registry[Critic] = Registry("DWA critic")


def register_critic(critic: Critic) -> Critic:
    """Add ``critic`` to :data:`CRITIC_REGISTRY` (a name may be registered once) and return it.

    A critic registered beyond the built-in ones is switched on by giving it a weight in
    ``DWAConfig(critics={name: weight})``.
    """
    CRITIC_REGISTRY.register(critic.name, critic)
    return critic


def critic_table(critics, weights, config, limits) -> np.ndarray:
    """The ``(1,)`` record array the kernel scores with: per critic of ``critics`` (in order) a field ``name``
    holding its weight (from ``weights (C,)``) and a field ``name__param`` for each of its parameters.

    Its dtype names the critics, so the kernel compiled for it (and cached by numba) calls exactly them.
    """
    fields, values = [], []
    for critic, weight in zip(critics, weights, strict=True):
        params = critic.parameters(config, limits)
        fields.append((critic.name, np.float64))
        values.append(float(weight))
        fields += [(f"{critic.name}__{name}", np.float64) for name in critic.params._fields]
        values += [float(value) for value in params]
    table = np.zeros(1, dtype=np.dtype(fields, align=True))
    table[0] = tuple(values)
    return table
