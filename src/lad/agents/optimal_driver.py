"""The optimal (non-disabled) driver, thesis §5.1.1: global plan to the next goal, DWA to follow it, escape.

Each tick, for every wheelchair of the batch: replan from where it is about once a second (the cost-to-go field
of each goal is computed once per course and cached by the planner), let the DWA controller follow the plan,
and when the chair is in contact, about to be, or has no admissible control, back it up in a straight line
(the escape recovery) before handing back to the controller. When it makes no progress for a while (wedged
at a door frame, or unable to turn to a goal's heading beside a wall) it plans a footprint-aware maneuver
(:mod:`lad.control.maneuver`: back up, turn, go again) to a pose a little further along its plan, or to the
goal itself when that is near, and drives it; only when no maneuver is found does it fall back to the
straight back-up. It also maneuvers *before* stalling: at each replan it looks along the plan ahead for a
stretch where the footprint, placed on the plan and facing along it, would overlap a wall
(:func:`lad.control.path_conflicts.first_conflict`: a bend in a narrow hall, a door just before a goal) and
drives a maneuver through it, once per such stretch and leg. Its output is the *intended* command: what a
driver without a disability would do from the current state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numba as nb
import numpy as np

from lad.agents.observation import RobotObservation
from lad.control.dwa import DriveLimits, DWAConfig, DWAController, DWAResult
from lad.control.failures import ControlStatus
from lad.control.goal_checker import (
    BLOCKED_PARAMS,
    BLOCKED_STATE,
    PROGRESS_PARAMS,
    PROGRESS_STATE,
    BlockedChecker,
    BlockedConfig,
    GoalChecker,
    ProgressChecker,
    ProgressConfig,
    blocked_step,
    progress_step,
)
from lad.control.maneuver import ManeuverConfig, ManeuverPlanner, ManeuverTracker, first_motion
from lad.control.path_conflicts import first_conflict
from lad.control.path_geometry import point_along_path, point_to_path_distance
from lad.control.planner import NoPathError, Planner, PlannerConfig, Replanner
from lad.control.recovery import (
    ESCAPE_PARAMS,
    ESCAPE_STATE,
    EscapeConfig,
    EscapeRecovery,
    escape_step,
    needs_escape_one,
)
from lad.control.rollout import MODE_TURN_BLOCKED, MODE_TURN_TO_GOAL, back_up_clear
from lad.core.errors import ConfigError
from lad.core.kinematics import wrap_angle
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
    progress: ProgressConfig = field(default_factory=ProgressConfig)  # no progress for this long: maneuver
    blocked: BlockedConfig = field(default_factory=BlockedConfig)  # held back (by the safety layer): maneuver
    maneuver: ManeuverConfig = field(default_factory=ManeuverConfig)
    # Kept in place by the DWA itself, short of the goal (every rollout refused beside a wall, the command
    # dithering about zero, so the blocked checker never sees a command): within this of where it stood ...
    idle_xy: float = 0.02  # [m]
    idle_yaw: float = 0.05  # [rad]
    idle_allowance: float = 1.5  # [s] ... for this long is a stall (a maneuver, or the back-up)
    maneuvers: bool = True  # False: a stall only backs up straight and replans
    maneuver_ahead: float = 2.0  # [m] along the plan past the wheelchair, where a maneuver ends ...
    maneuver_goal_within: float = 2.5  # [m] ... or at the goal itself, when the plan reaches it within this
    # Anticipation: where the footprint, placed on the plan ahead and facing along it, would touch a wall (a
    # bend in a narrow hall, a door just before a goal), maneuver through that stretch before stalling in it.
    anticipate: bool = True
    conflict_lookahead: float = 2.5  # [m] of plan ahead searched for a conflict, at each replan
    conflict_depth: float = -0.08  # [m] a conflict's footprint overlaps a wall by more than this (see first_conflict)
    conflict_past: float = 1.0  # [m] past the conflict's end along the plan, where the maneuver ends ...
    conflict_goal_within: float = 1.5  # [m] ... or at the goal, when it lies within this past the conflict
    # A maneuver off its plan (tracking error, or started while still moving) or held by the safety layer is
    # planned afresh from where the wheelchair is, to the same end, this many times at most.
    maneuver_replans: int = 4
    # ... unless, merely off the plan, the fresh maneuver costs this much more than the rest of the old one [m]
    carry_on_slack: float = 1.0
    goal_xy_tolerance: float = 0.25  # [m]
    goal_yaw_tolerance: float = 0.35  # [rad]

    def __post_init__(self) -> None:
        if isinstance(self.maneuver_replans, bool) or not isinstance(self.maneuver_replans, int) \
                or self.maneuver_replans < 0:
            raise ConfigError("OptimalDriverConfig", "maneuver_replans", self.maneuver_replans, "an integer >= 0")
        if not (np.isfinite(self.replan_period) and self.replan_period >= 0):
            raise ConfigError("OptimalDriverConfig", "replan_period", self.replan_period, "a time >= 0 [s]")
        for name, unit in (("idle_xy", "m"), ("idle_yaw", "rad"), ("idle_allowance", "s")):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError("OptimalDriverConfig", name, value, f"a number > 0 [{unit}]")
        for name in ("carry_on_slack", "maneuver_ahead", "maneuver_goal_within", "conflict_lookahead", "conflict_past",
                     "conflict_goal_within"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError("OptimalDriverConfig", name, value, "a distance > 0 [m]")


# Status codes as plain ints for the kernels (numpy treats an IntEnum member as an object, slowly).
_OK, _ARRIVED, _ESCAPING = int(ControlStatus.OK), int(ControlStatus.ARRIVED), int(ControlStatus.ESCAPING)
# dtype objects, not scalar types: numpy converts a type to a dtype on every call (these run every tick).
_BOOL, _INT8 = np.dtype(np.bool_), np.dtype(np.int8)


#: The driver's per-wheelchair state, one element per wheelchair, which its bookkeeping kernels read and change
#: in place: its own fields, then the progress and blocked checkers' and the escape's records (the
#: :class:`ProgressChecker`, :class:`BlockedChecker` and :class:`EscapeRecovery` of the driver keep their
#: state in these fields).
DRIVER_STATE = np.dtype([
    ("goal", np.float64, (3,)),  # [m, m, rad]
    ("maneuvering", np.bool_),  # a maneuver runs this tick
    ("stalled", np.bool_),  # out: a stall to recover from
    ("turn_at_goal", np.bool_),  # out: at the goal's position and unable to turn there the short way
    ("recovering", np.bool_),  # the maneuver running is a stall's recovery
    ("last_twist", np.float64, (2,)),  # [m/s, rad/s] last tick's command
    ("rest_pose", np.float64, (3,)),  # where the wheelchair has stood still since (the idle check)
    ("rest_waited", np.float64),  # [s] how long it has stood there with the DWA OK
    ("progress", PROGRESS_STATE),
    ("blocked", BLOCKED_STATE),
    ("escape", ESCAPE_STATE),
], align=True)

#: The constants of the driver's bookkeeping kernels, one record (``OptimalDriver.kernel_params``).
DRIVER_PARAMS = np.dtype([
    ("period", np.float64),  # [s] the control period
    ("rotate_to_goal_distance", np.float64),  # [m] the DWA's: within this of the goal it turns to its heading
    ("xy_tolerance", np.float64),  # [m] the goal's
    ("yaw_tolerance", np.float64),  # [rad] the goal's
    ("stopped_speed", np.float64),  # [m/s] the goal checker's
    ("idle_xy", np.float64),  # [m] within this of where it stood ...
    ("idle_yaw", np.float64),  # [rad] ... and this ...
    ("idle_allowance", np.float64),  # [s] ... for this long with the DWA OK is a stall
    ("resolution", np.float64),  # [m] the grid's: the back-up check's step
    ("margin", np.float64),  # [m] the DWA's clearance margin
    ("progress", PROGRESS_PARAMS),
    ("blocked", BLOCKED_PARAMS),
    ("escape", ESCAPE_PARAMS),
], align=True)


@nb.njit(cache=True, inline="always")
def _find_stalls(poses, velocities, active, state, dwa, params):
    """Step 1 of the driver's bookkeeping, per wheelchair of the :data:`DRIVER_STATE` records ``state (B,)``, with
    the DWA's result ``dwa (B,)`` (``DWAResult.table``) and the :data:`DRIVER_PARAMS` record ``params (1,)``:
    the progress and blocked checkers (updated in place), ``stalled`` where either fires for an active
    wheelchair that is neither maneuvering nor escaping, or where the wheelchair has stayed within ``idle_xy``
    [m] and ``idle_yaw`` [rad] of ``rest_pose`` for ``idle_allowance`` [s] (``rest_waited``) while the DWA
    reports OK; the checkers restart for those and for every wheelchair busy with a recovery. And
    ``turn_at_goal``: where the DWA turns to the goal's heading (within ``rotate_to_goal_distance`` [m] of its
    position, or within the goal's ``xy_tolerance`` [m] at rest, below the stopped speed [m/s]), not yet facing
    it (the ``yaw_tolerance`` [rad]), the DWA cannot turn the short way (it follows the path instead, its back
    to a wall, or turns the long way round): a maneuver to the goal's pose does better. Returns whether any
    wheelchair is stalled or turning at its goal."""
    p = params[0]
    fired = False
    for b in range(poses.shape[0]):
        s, d = state[b], dwa[b]
        goal, rest_pose, escaping = s.goal, s.rest_pose, s.escape.active
        heading_error = wrap_angle(goal[2] - poses[b, 2])
        # Where the DWA itself turns to the goal's heading: near its position, or stopped within the tolerance.
        distance = math.hypot(goal[0] - poses[b, 0], goal[1] - poses[b, 1])
        at_goal = distance < p.rotate_to_goal_distance or (distance < p.xy_tolerance
                                                           and abs(velocities[b, 0]) <= p.stopped_speed)
        long_way = d.mode != MODE_TURN_TO_GOAL or (d.commands[1] * heading_error < 0.0
                                                   and 0.5 < abs(heading_error) < 2.5)
        s.turn_at_goal = (at_goal and abs(heading_error) > p.yaw_tolerance and long_way and active[b]
                          and not s.maneuvering and not escaping)
        slow = progress_step(s.progress, d.distance_to_goal, heading_error, True, p.period, p.progress)
        held = blocked_step(s.blocked, s.last_twist[0], s.last_twist[1], velocities[b, 0], velocities[b, 1],
                            p.period, p.blocked)
        # The DWA itself keeping the chair in place short of the goal (dithering about zero where its turn on
        # the spot and every other rollout are refused beside a wall) is as much a stall as the safety layer
        # holding it, and noticed as soon: long before the progress checker would.
        moved = math.hypot(poses[b, 0] - rest_pose[0], poses[b, 1] - rest_pose[1]) > p.idle_xy or abs(
            wrap_angle(poses[b, 2] - rest_pose[2])) > p.idle_yaw
        if moved or d.status != _OK:
            rest_pose[0], rest_pose[1], rest_pose[2] = poses[b, 0], poses[b, 1], poses[b, 2]
            s.rest_waited = 0.0
        else:
            s.rest_waited += p.period
        idle = s.rest_waited >= p.idle_allowance - 1e-9
        # Turning on the spot where no way round is clear (away from the goal: there the maneuver to the goal's
        # pose above is the answer) will stall part-way: maneuver now, from here, not after the wasted turn.
        blocked_turn = d.mode == MODE_TURN_BLOCKED and not at_goal
        s.stalled = (slow or held or idle or blocked_turn) and active[b] and not s.maneuvering and not escaping
        if s.stalled or s.maneuvering or escaping:
            s.progress.best, s.progress.best_heading, s.progress.waited = np.inf, np.inf, 0.0
            s.blocked.waited = 0.0
            s.rest_waited = 0.0
        fired = fired or s.stalled or s.turn_at_goal
    return fired


@nb.njit(cache=True, inline="always")
def _compose_steps(active, contact, poses, state, dwa, params, grid, twist, status, arrived, escaping):
    """Step 2, per wheelchair: start an escape where one is needed (a stall with no maneuver, contact, no valid
    control, too close) and the way back is clear (the footprint backed up 5 cm keeps the DWA's margin, see
    :meth:`DWAController.can_back_up`; ``grid``: the first four of ``DWAController.obstacle_model``); run the
    escapes (stopping where the way back is no longer clear); the command ``twist`` (the escape's back-up, or
    the DWA's; zero once the lap is over; copied to ``last_twist`` for the next tick's blocked checker), the
    status, arrival and whether a recovery is running. Maneuvers' commands are filled in afterwards."""
    p = params[0]
    field, frame, grid_params, circles = grid
    for b in range(poses.shape[0]):
        s, d = state[b], dwa[b]
        escape = s.escape
        trigger = s.stalled or needs_escape_one(contact[b], d.status, d.clearance, p.escape.trigger_clearance)
        # The way back matters only to an escape that may start or is running: most ticks skip the check.
        clear_behind = True
        if escape.active or (active[b] and not s.maneuvering and trigger):
            clear_behind = back_up_clear(poses[b:b + 1], 0.05, p.resolution, p.margin, field, frame, grid_params,
                                         circles)[0]
        start = active[b] and not s.maneuvering and clear_behind and trigger
        v = escape_step(escape, start, not clear_behind, poses[b, 0], poses[b, 1], p.escape)
        if not active[b]:
            twist[b, 0], twist[b, 1] = 0.0, 0.0
        elif escape.active:
            twist[b, 0], twist[b, 1] = v, 0.0
        else:
            twist[b, 0], twist[b, 1] = d.commands[0], d.commands[1]
        s.last_twist[0], s.last_twist[1] = twist[b, 0], twist[b, 1]
        busy = escape.active or s.maneuvering
        escaping[b] = escape.active or (s.maneuvering and s.recovering)
        status[b] = _ESCAPING if busy else d.status
        arrived[b] = active[b] and not busy and d.status == _ARRIVED


@nb.njit(cache=True)
def _compose(active, contact, poses, state, dwa, params, grid, twist, status, arrived, escaping) -> None:
    """Step 2 alone (:func:`_compose_steps`); the tick's outputs ``twist (B, 2)``, ``status (B,)`` int8,
    ``arrived``, ``escaping (B,)`` bool are written in place."""
    _compose_steps(active, contact, poses, state, dwa, params, grid, twist, status, arrived, escaping)


@nb.njit(cache=True)
def _bookkeeping(poses, velocities, active, contact, twist, status, arrived, escaping, state, dwa, params,
                 grid) -> bool:
    """Steps 1 and 2 in one call (both inlined here), unless step 1 finds a wheelchair stalled or turning at its
    goal: then it returns False with step 2 not run, for the caller to plan the maneuvers and run
    :func:`_compose` itself. True when both ran. The arguments: the tick's observation and outputs, then the
    records as in :func:`_find_stalls` and the obstacle model as in :func:`_compose_steps`."""
    if _find_stalls(poses, velocities, active, state, dwa, params):
        return False
    _compose_steps(active, contact, poses, state, dwa, params, grid, twist, status, arrived, escaping)
    return True


class DriverDecision(NamedTuple):
    """What the optimal driver decided this tick, per wheelchair."""

    twist: np.ndarray  # (B, 2) [m/s, rad/s] the intended command
    status: np.ndarray  # (B,) int8 ControlStatus
    arrived: np.ndarray  # (B,) bool: at the current goal (position and heading), stopped
    escaping: np.ndarray  # (B,) bool: an escape sequence is running (a back-up, or a maneuver out of a stall)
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
        self.maneuver_planner = ManeuverPlanner(course.grid, limits.footprint, cfg.maneuver,
                                                circle_excess=cfg.dwa.footprint_circle_excess,
                                                circle_rows=cfg.dwa.footprint_circle_rows)
        self.kernel_params = self._pack_params()  # (1,) DRIVER_PARAMS
        self._grid = self.controller.obstacle_model[:4]  # (field, frame, grid_params, circles)
        self.reset(np.zeros((0, 3)))

    def _pack_params(self) -> np.ndarray:
        """The ``(1,)`` :data:`DRIVER_PARAMS` record of the configuration."""
        cfg = self.config
        params = np.zeros(1, DRIVER_PARAMS)
        p = params[0]
        p["period"] = cfg.dwa.control_period
        p["rotate_to_goal_distance"] = cfg.dwa.rotate_to_goal_distance
        p["xy_tolerance"], p["yaw_tolerance"] = cfg.goal_xy_tolerance, cfg.goal_yaw_tolerance
        p["stopped_speed"] = self.goal_checker.stopped_speed
        p["idle_xy"], p["idle_yaw"], p["idle_allowance"] = cfg.idle_xy, cfg.idle_yaw, cfg.idle_allowance
        p["resolution"], p["margin"] = self.controller.obstacle_model[4:]
        p["progress"] = cfg.progress.as_record()[0]
        p["blocked"] = cfg.blocked.as_record()[0]
        p["escape"] = cfg.escape.as_record()[0]
        return params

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
        goals = np.array(goals, dtype=np.float64).reshape(-1, 3)
        n, cfg = len(goals), self.config
        # The kernels' state, one record per wheelchair; the attributes below are views of its fields, changed
        # in place only, never replaced before the next reset.
        self.state = state = np.zeros(n, DRIVER_STATE)
        state["goal"] = state["rest_pose"] = goals
        self.goals = state["goal"]  # (B, 3) [m, m, rad]
        self._maneuvering = state["maneuvering"]  # (B,) this tick's, filled by act
        self._stalled = state["stalled"]  # (B,) this tick's, filled by _find_stalls
        self._turn_at_goal = state["turn_at_goal"]  # (B,) likewise
        self._recovering = state["recovering"]  # the maneuver running is a stall's recovery
        self._last_twist = state["last_twist"]  # (B, 2) [m/s, rad/s]
        self._rest_waited = state["rest_waited"]  # [s] how long it has stood still with the DWA OK
        self.escape = EscapeRecovery(n, cfg.escape, state=state["escape"])
        self.progress = ProgressChecker(n, cfg.progress, state=state["progress"])
        self.blocked = BlockedChecker(n, cfg.blocked, state=state["blocked"])
        self._replanners = [Replanner(self.planner, cfg.replan_period) for _ in range(n)]
        self._reference: list[np.ndarray | None] = [None] * n
        dwa = self.controller.config
        self._dwa = DWAResult.empty(n, dwa.weights, dwa.critic_names)  # overwritten each tick
        self._trackers: list[ManeuverTracker | None] = [None] * n
        self._tried: list[list[np.ndarray]] = [[] for _ in range(n)]  # conflicts of this leg already maneuvered
        self._turned_at_goal = np.zeros(n, dtype=bool)  # per wheelchair: a maneuver to this leg's goal was tried
        # per wheelchair: (pose, first motion) of the last maneuver the wheelchair could not even begin
        self._refused: list[tuple[np.ndarray, int] | None] = [None] * n
        self.maneuvers_started = 0  # since the last reset, for the curious
        self.maneuvers_anticipated = 0  # of those, started ahead of a conflict rather than after a stall

    def set_goal(self, b: int, goal: np.ndarray) -> None:
        """Wheelchair ``b`` drives to ``goal (3,)`` from now on (replans at its next tick)."""
        self.goals[b] = np.asarray(goal, dtype=np.float64)
        self._replanners[b].reset()
        self._reference[b] = None
        self._trackers[b] = None
        self._tried[b] = []
        self._turned_at_goal[b] = False
        self.progress.restart(np.arange(self.batch_size) == b)
        self._rest_waited[b] = 0.0

    def moved(self, b: int) -> None:
        """Wheelchair ``b`` was moved by hand (the instructor): drop its plan and any escape."""
        self._replanners[b].reset()
        self._reference[b] = None
        self._trackers[b] = None
        self._tried[b] = []
        self._turned_at_goal[b] = False
        self.progress.restart(np.arange(self.batch_size) == b)
        self._rest_waited[b] = 0.0
        mask = np.zeros(self.batch_size, dtype=bool)
        mask[b] = True
        self.escape.cancel(mask)

    def act(self, observation: RobotObservation, active: np.ndarray | None = None) -> DriverDecision:
        """The intended commands for this tick; wheelchairs not ``active (B,)`` get a zero command."""
        goals, trackers = self.goals, self._trackers
        n = len(goals)
        active = np.ones(n, _BOOL) if active is None else np.asarray(active, _BOOL)
        poses, velocities, time = observation.poses, observation.velocities, observation.time
        replanned = np.zeros(n, _BOOL)
        maneuvering = self._maneuvering
        any_maneuvering = False
        paths = []
        fresh = []  # wheelchairs with a fresh plan, neither maneuvering nor escaping: anticipation's candidates
        for b, replanner in enumerate(self._replanners):
            maneuvering[b] = tracking = trackers[b] is not None
            any_maneuvering = any_maneuvering or tracking
            if active[b] and replanner.due(time, goals[b]):
                replanner.update(time, poses[b], goals[b])
                replanned[b] = True
                if self._reference[b] is None:
                    self._reference[b] = replanner.path
                if not tracking and not self.escape.active[b]:
                    fresh.append(b)
            paths.append(replanner.path if replanner.path is not None else goals[b:b + 1, :2])
        # The DWA's result is read within this tick only: overwrite last tick's instead of allocating one.
        self.controller.compute(poses, velocities, paths, self.goals, out=self._dwa)
        cfg = self.config
        started = self.maneuvers_started
        if cfg.anticipate and cfg.maneuvers:
            for b in fresh:
                maneuvering[b] = self._anticipate(b, poses[b], paths[b])
        # No progress along the path for a while (wedged at a door frame, say), or held at rest by the safety
        # layer, is a cue to maneuver out of it, or failing that to back up and replan, as move_base's
        # recoveries do.
        stalled, turn_at_goal = self._stalled, self._turn_at_goal
        twist = np.empty((n, 2))
        status = np.empty(n, _INT8)
        arrived, escaping = np.empty(n, _BOOL), np.empty(n, _BOOL)
        records = (self.state, self._dwa.table, self.kernel_params, self._grid)
        if not _bookkeeping(poses, velocities, active, observation.contact, twist, status, arrived, escaping,
                            *records):
            if cfg.maneuvers:
                for b in np.flatnonzero(turn_at_goal & ~stalled):
                    maneuvering[b] = self._maneuver_to_goal(b, poses[b])
            for b in np.flatnonzero(stalled):
                if self._start_maneuver(b, poses[b]):
                    maneuvering[b] = True
                    stalled[b] = False
                else:
                    self._replanners[b].reset()  # the next tick plans afresh from where the escape leaves it
            _compose(active, observation.contact, poses, *records, twist, status, arrived, escaping)
        if any_maneuvering or self.maneuvers_started > started:  # a maneuver is running (each start counts)
            for b in np.flatnonzero(maneuvering):
                twist[b] = self._drive_maneuver(b, poses[b], velocities[b])
                if not active[b]:
                    twist[b] = 0.0
                self._last_twist[b] = twist[b]
        path_distance = np.empty(n)
        for b, reference in enumerate(self._reference):
            path_distance[b] = point_to_path_distance(poses[b, 0], poses[b, 1],
                                                      reference if reference is not None else paths[b])
        return DriverDecision(twist, status, arrived, escaping, replanned, path_distance)

    def _anticipate(self, b: int, pose: np.ndarray, path: np.ndarray) -> bool:
        """Start a maneuver for wheelchair ``b`` through the first conflict of its fresh plan ``path`` within
        ``conflict_lookahead`` (see :mod:`lad.control.path_conflicts`), once per conflict and leg; whether one
        was started. The maneuver ends ``conflict_past`` beyond the conflict, or at the goal."""
        cfg = self.config
        conflict = first_conflict(self.maneuver_planner, path, length=cfg.conflict_lookahead,
                                  depth=cfg.conflict_depth)
        if conflict is None:
            return False
        where = point_along_path(path, conflict[0])
        if any(np.hypot(*(where - seen)) < 0.5 for seen in self._tried[b]):
            return False  # tried already (or the maneuver through it has just ended here)
        self._tried[b].append(where)
        goal = self.goals[b]
        target = self.maneuver_planner.target_along(pose, path, goal, ahead=conflict[1] + cfg.conflict_past,
                                                    goal_within=conflict[1] + cfg.conflict_goal_within)
        maneuver = None if target is None else self.maneuver_planner.plan(pose, target)
        if maneuver is None:
            return False
        self._trackers[b] = ManeuverTracker(maneuver, cfg.maneuver, cfg.dwa.control_period)
        self._recovering[b] = False
        self.maneuvers_started += 1
        self.maneuvers_anticipated += 1
        return True

    def _maneuver_to_goal(self, b: int, pose: np.ndarray) -> bool:
        """At its goal's position, facing away, wheelchair ``b`` cannot turn there the short way: plan a
        maneuver to the goal's pose (back up, turn, come back), once per leg; whether one was started."""
        if self._turned_at_goal[b]:
            return False
        self._turned_at_goal[b] = True
        maneuver = self.maneuver_planner.plan(pose, self.goals[b])
        if maneuver is None:
            return False
        self._trackers[b] = ManeuverTracker(maneuver, self.config.maneuver, self.config.dwa.control_period)
        self._recovering[b] = False
        self.maneuvers_started += 1
        return True

    def _start_maneuver(self, b: int, pose: np.ndarray) -> bool:
        """Plan a maneuver for wheelchair ``b`` from ``pose`` along a fresh plan; whether one was found."""
        if not self.config.maneuvers:
            return False
        goal = self.goals[b]
        try:
            path = self.planner.plan(pose, goal)
        except NoPathError:
            path = self._replanners[b].path
        if path is None or len(path) < 2:
            return False
        target = self.maneuver_planner.target_along(pose, path, goal, ahead=self.config.maneuver_ahead,
                                                    goal_within=self.config.maneuver_goal_within)
        # A maneuver the wheelchair could not even begin from here (the safety layer, whose model of the
        # footprint and its margins is not the search's, refused its first motion) would only be found again.
        refused = self._refused[b]
        banned = refused[1] if refused is not None and np.hypot(*(pose[:2] - refused[0][:2])) < 0.05 and abs(
            wrap_angle(pose[2] - refused[0][2])) < 0.05 else 0
        maneuver = None if target is None else self.maneuver_planner.plan(pose, target, banned=banned)
        if maneuver is None:
            return False
        self._trackers[b] = ManeuverTracker(maneuver, self.config.maneuver, self.config.dwa.control_period)
        self._recovering[b] = True
        self.maneuvers_started += 1
        return True

    def _drive_maneuver(self, b: int, pose: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """This tick's command of wheelchair ``b``'s maneuver; when it ends, the controller plans afresh.

        A maneuver is driven in closed loop: when the wheelchair is off its plan at the start of a segment, or
        the safety layer holds it, the rest is planned again from where it is (the refused motion excluded)."""
        tracker = self._trackers[b]
        twist = tracker.command(pose, velocity)
        if tracker.off_plan or tracker.failed:
            fresh = self._replan_maneuver(pose, tracker)
            # A few centimetres off before a driven segment, a detour (turns back and forth) may cost more than
            # going on; before a turn on the spot, the swing from here is not the one that was checked.
            if fresh is not None and not tracker.failed and not tracker.turn_next and fresh.maneuver.cost > (
                    tracker.remaining_cost() + self.config.carry_on_slack):
                fresh = None
            if fresh is not None:
                self._trackers[b] = tracker = fresh
                twist = tracker.command(pose, velocity)
            elif tracker.off_plan:
                tracker.carry_on()
                twist = tracker.command(pose, velocity)
        if tracker.done:
            if tracker.failed and not tracker.moved:
                self._refused[b] = (tracker.maneuver.poses[0].copy(), first_motion(tracker.maneuver))
            self._trackers[b] = None
            self._replanners[b].reset()
        return twist

    def _replan_maneuver(self, pose: np.ndarray, tracker: ManeuverTracker) -> ManeuverTracker | None:
        """A tracker for a fresh maneuver from ``pose`` to where ``tracker``'s ends, or None (none found, or
        the budget of ``maneuver_replans`` spent)."""
        cfg = self.config
        if tracker.replans >= cfg.maneuver_replans:
            return None
        # Held where it started: every motion refused here so far stays banned (the safety layer refusing a
        # forward arc and then a turn must not be offered the forward arc again).
        start = tracker.maneuver.poses[0]
        here = np.hypot(*(pose[:2] - start[:2])) < 0.02 and abs(
            wrap_angle(pose[2] - start[2])) < 0.02
        refused = tracker.refused if here else ()
        if tracker.failed and tracker.held_kind not in refused:
            refused = (*refused, tracker.held_kind)
        maneuver = self.maneuver_planner.plan(pose, tracker.target, banned=refused)
        if maneuver is None:
            return None
        fresh = ManeuverTracker(maneuver, cfg.maneuver, cfg.dwa.control_period)
        fresh.replans = tracker.replans + 1
        fresh.refused = refused
        return fresh
