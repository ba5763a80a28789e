"""The DWA's critics: one module each, a numba function scoring one rollout, registered by name.

Named after Navigation2's DWB critics (``nav2_dwb_controller/dwb_critics``, one class per critic). The nine
built-in ones (:data:`BUILT_IN`) are weighted by the :class:`lad.control.dwa.DWAConfig` field of the same name,
any other by ``DWAConfig(critics={name: weight})``. Every score is a cost (lower is better) in the
unit its module states; the controller adds ``weight * score`` over the critics. A critic's lifecycle in one
:meth:`~lad.control.dwa.DWAController.compute` call (the kernel, :mod:`lad.control.rollout`, runs it):

1. **prepare** — once per wheelchair: the local path ahead (:mod:`.local_path`), the footprint's clearance
   (:mod:`.footprint`), the mode (follow the path, or turn on the spot to the path or to the goal);
2. **score** — for each admissible sample of the dynamic window: ``score(rollout, params)``, with the sample's
   :class:`~lad.control.critics.base.Rollout` (its pose, path distances, clearance cost, velocities) and the
   critic's own parameters (a NamedTuple of floats beside the function);
3. **debrief** — each critic's unweighted score for the chosen sample (``DWAResult.critic_costs``), and the
   sample itself (``DWAResult.rollout(b)``).

Adding a critic is one file::

    # fast_turns.py
    from typing import NamedTuple

    import numba as nb

    from lad.control.critics import Critic, register_critic

    class FastTurnsParams(NamedTuple):
        free_rate: float = 0.5  # [rad/s] turning this fast costs nothing

    @nb.njit
    def fast_turns(rollout, params):
        \"\"\"[rad/s] of turn rate beyond params.free_rate.\"\"\"
        return max(abs(rollout.w) - params.free_rate, 0.0)

    register_critic(Critic("fast_turns", fast_turns, FastTurnsParams))

plus its weight in the controller's config, ``DWAConfig(critics={"fast_turns": 2.0})`` (import the file first,
so it registers). A critic whose parameters come from the controller passes ``configure=lambda config, limits:
FastTurnsParams(free_rate=...)``. Every critic, built-in or not, goes through the same kernel: the controller's
:func:`~lad.control.critics.base.critic_table` names them, and :mod:`.scoring` calls each one inlined.
"""

from __future__ import annotations

from lad.control.critics import (
    footprint_clearance,
    goal_align,
    goal_dist,
    oscillation,
    path_align,
    path_angle,
    path_dist,
    prefer_forward,
    rotate_to_goal,
)
from lad.control.critics.base import (
    CRITIC_REGISTRY,
    ROLLOUT_WIDTH,
    Critic,
    NoParams,
    Rollout,
    critic_table,
    register_critic,
)
from lad.control.critics.footprint import cover_footprint, field_at, footprint_clearance_at
from lad.control.critics.footprint_clearance import footprint_clearance_cost
from lad.control.critics.local_path import (
    local_path_segments,
    nearest_on_local_path,
    point_at_arc,
    prepare_local_path,
    project_on_path,
)
from lad.control.critics.oscillation import OSCILLATION_ANGULAR_DEADBAND, OSCILLATION_LINEAR_DEADBAND
from lad.control.critics.scoring import forward_point_weighted, score_critics, score_forward_critics

#: The built-in critics, in the order of ``DWAResult.critic_costs``'s first columns.
BUILT_IN: tuple[Critic, ...] = tuple(module.CRITIC for module in (
    path_align, path_dist, goal_dist, goal_align, path_angle, footprint_clearance, oscillation, prefer_forward,
    rotate_to_goal))
#: Their names.
CRITICS: tuple[str, ...] = tuple(c.name for c in BUILT_IN)
(PATH_ALIGN, PATH_DIST, GOAL_DIST, GOAL_ALIGN, PATH_ANGLE, FOOTPRINT_CLEARANCE, OSCILLATION, PREFER_FORWARD,
 ROTATE_TO_GOAL) = range(len(CRITICS))

__all__ = [
    "BUILT_IN", "CRITICS", "CRITIC_REGISTRY", "OSCILLATION_ANGULAR_DEADBAND", "OSCILLATION_LINEAR_DEADBAND",
    "ROLLOUT_WIDTH", "Critic", "NoParams", "Rollout", "cover_footprint", "critic_table", "field_at",
    "footprint_clearance_at", "footprint_clearance_cost", "forward_point_weighted", "local_path_segments",
    "nearest_on_local_path", "point_at_arc", "prepare_local_path", "project_on_path", "register_critic",
    "score_critics", "score_forward_critics",
]
