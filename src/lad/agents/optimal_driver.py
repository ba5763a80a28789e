"""The optimal (non-disabled) driver, thesis §5.1.1: global plan to the next goal, DWA to follow it, escape.

Each tick, for every wheelchair of the batch: replan from where it is about once a second (the cost-to-go field
of each goal is computed once per course and cached by the planner), let the DWA controller follow the plan,
and when the chair is in contact, about to be, or has no admissible control, back it up in a straight line
(the escape recovery) before handing back to the controller. Its output is the *intended* command: what a
driver without a disability would do from the current state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lad.agents.observation import RobotObservation
from lad.control.dwa import DriveLimits, DWAConfig, DWAController
from lad.control.failures import ControlStatus
from lad.control.goal_checker import GoalChecker, ProgressChecker, ProgressConfig
from lad.control.path_geometry import distance_to_path
from lad.control.planner import Planner, PlannerConfig, Replanner
from lad.control.recovery import EscapeConfig, EscapeRecovery, needs_escape
from lad.core.errors import ConfigError
from lad.world.course import Course


@dataclass(frozen=True, kw_only=True)
class OptimalDriverConfig:
    """The optimal driver's planner, local controller, goal tolerances and escape behaviour."""

    replan_period: float = 1.0  # [s] (thesis: about once a second)
    # A high cost weight keeps plans in the middle of doorways and aisles: with the default 1.0 the plan
    # cuts door frames diagonally and the chair's front (0.8 m ahead of the axle) wedges on them.
    planner: PlannerConfig = field(default_factory=lambda: PlannerConfig(cost_weight=5.0))
    dwa: DWAConfig = field(default_factory=DWAConfig)
    escape: EscapeConfig = field(default_factory=EscapeConfig)
    progress: ProgressConfig = field(default_factory=ProgressConfig)  # no progress for this long: back up, replan
    goal_xy_tolerance: float = 0.25  # [m]
    goal_yaw_tolerance: float = 0.35  # [rad]

    def __post_init__(self) -> None:
        if not (np.isfinite(self.replan_period) and self.replan_period >= 0):
            raise ConfigError("OptimalDriverConfig", "replan_period", self.replan_period, "a time >= 0 [s]")


@dataclass(frozen=True)
class DriverDecision:
    """What the optimal driver decided this tick, per wheelchair."""

    twist: np.ndarray  # (B, 2) [m/s, rad/s] the intended command
    status: np.ndarray  # (B,) int8 ControlStatus
    arrived: np.ndarray  # (B,) bool: at the current goal (position and heading), stopped
    escaping: np.ndarray  # (B,) bool: an escape sequence is running
    replanned: np.ndarray  # (B,) bool: a new plan was made this tick
    path_distance: np.ndarray  # (B,) [m] from the leg's planned path (see OptimalDriver.reference_paths)


class OptimalDriver:
    """Planner + DWA + escape for a batch of wheelchairs on one course.

    Args:
        course: where it drives.
        limits: the wheelchair's speed and acceleration limits and footprint (``DriveLimits.from_spec(spec)``).
        config: planner, controller and escape settings.
        planner: share one planner (and its cached cost-to-go fields) between drivers on the same course.
    """

    def __init__(self, course: Course, limits: DriveLimits, config: OptimalDriverConfig | None = None, *,
                 planner: Planner | None = None):
        self.course = course
        self.limits = limits
        self.config = config or OptimalDriverConfig()
        cfg = self.config
        self.planner = planner or Planner(course.grid, limits.footprint, cfg.planner)
        self.goal_checker = GoalChecker(xy_tolerance=cfg.goal_xy_tolerance, yaw_tolerance=cfg.goal_yaw_tolerance)
        self.controller = DWAController(course.grid, limits, cfg.dwa, goal_checker=self.goal_checker)
        self.goals = np.zeros((0, 3))
        self._replanners: list[Replanner] = []
        self._reference: list[np.ndarray | None] = []
        self.escape = EscapeRecovery(0, cfg.escape)
        self.progress = ProgressChecker(0, cfg.progress)

    @property
    def batch_size(self) -> int:
        """B."""
        return len(self.goals)

    @property
    def paths(self) -> list[np.ndarray | None]:
        """Each wheelchair's current plan ``(K, 2)`` (None before the first tick)."""
        return [r.path for r in self._replanners]

    @property
    def reference_paths(self) -> list[np.ndarray | None]:
        """Each wheelchair's plan for its current leg: the first plan made towards the current goal (or since the
        instructor last moved it). Replanning from where the chair is every second would hide any drift, so
        the path-distance metric measures against this one."""
        return list(self._reference)

    def reset(self, goals: np.ndarray) -> None:
        """Start driving a batch towards ``goals (B, 3)``."""
        self.goals = np.array(goals, dtype=np.float64).reshape(-1, 3)
        self._replanners = [Replanner(self.planner, self.config.replan_period) for _ in range(len(self.goals))]
        self._reference: list[np.ndarray | None] = [None] * len(self.goals)
        self.escape = EscapeRecovery(len(self.goals), self.config.escape)
        self.progress = ProgressChecker(len(self.goals), self.config.progress)

    def set_goal(self, b: int, goal: np.ndarray) -> None:
        """Wheelchair ``b`` drives to ``goal (3,)`` from now on (replans at its next tick)."""
        self.goals[b] = np.asarray(goal, dtype=np.float64)
        self._replanners[b].reset()
        self._reference[b] = None
        self.progress.restart(np.arange(self.batch_size) == b)

    def moved(self, b: int) -> None:
        """Wheelchair ``b`` was moved by hand (the instructor): drop its plan and any escape."""
        self._replanners[b].reset()
        self._reference[b] = None
        self.progress.restart(np.arange(self.batch_size) == b)
        mask = np.zeros(self.batch_size, dtype=bool)
        mask[b] = True
        self.escape.cancel(mask)

    def act(self, observation: RobotObservation, active: np.ndarray | None = None) -> DriverDecision:
        """The intended commands for this tick; wheelchairs not ``active (B,)`` get a zero command."""
        n = self.batch_size
        active = np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        poses, time = observation.poses, observation.time
        replanned = np.zeros(n, dtype=bool)
        paths = []
        for b, replanner in enumerate(self._replanners):
            if active[b] and replanner.due(time, self.goals[b]):
                replanner.update(time, poses[b], self.goals[b])
                replanned[b] = True
                if self._reference[b] is None:
                    self._reference[b] = replanner.path
            paths.append(replanner.path if replanner.path is not None else self.goals[b:b + 1, :2])
        result = self.controller.compute(poses, observation.velocities, paths, self.goals)
        # No progress along the path for a while (wedged at a door frame, say) is a cue to back up and
        # replan, as move_base's recoveries do; turning on the spot counts as progress.
        stalled = active & self.progress.update(result.distance_to_goal, self.config.dwa.control_period,
                                                turning=(result.mode == 1) | (result.mode == 2))
        # Back up only where the way back is clear (and stop backing up when it no longer is).
        clear_behind = self.controller.can_back_up(poses, 0.05)
        trigger = stalled | needs_escape(observation.contact, result.status, result.clearance,
                                         self.config.escape.trigger_clearance)
        self.escape.start(active & clear_behind & trigger & ~self.escape.active, poses)
        for b in np.flatnonzero(stalled):
            self._replanners[b].reset()  # the next tick plans afresh from where the escape leaves it
        self.progress.restart(stalled)
        escape_twist = self.escape.command(poses, blocked=~clear_behind)
        escaping = self.escape.active.copy()
        twist = np.where(escaping[:, None], escape_twist, result.commands)
        twist[~active] = 0.0
        status = np.where(escaping, ControlStatus.ESCAPING, result.status).astype(np.int8)
        arrived = active & ~escaping & (result.status == ControlStatus.ARRIVED)
        path_distance = np.array([distance_to_path(poses[b:b + 1, :2], self._reference[b] if self._reference[b]
                                                   is not None else paths[b])[0] for b in range(n)])
        return DriverDecision(twist, status, arrived, escaping, replanned, path_distance)
