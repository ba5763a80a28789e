"""Dynamic Window Approach local controller (Fox, Burgard & Thrun, 1997), built from DWB-style critics.

Each control period, for each wheelchair: the *dynamic window* is the set of (linear, angular) velocities
reachable from the measured velocity within one control period under the acceleration limits, clipped to
the speed limits (and to the speed from which the wheelchair can still slow down for the path's bends and
stop at the goal); it is sampled on a regular grid; each sample is rolled out along its circular arc for
``sim_time`` with :func:`lad.core.kinematics.diff_drive_step_one` (the simulator's own kinematics); a rollout
whose footprint would come within ``clearance_margin`` of an obstacle before the wheelchair could stop is
inadmissible; the admissible ones are scored by the weighted critics of :mod:`lad.control.critics`, and the
cheapest one is commanded. Facing far from the path ahead, or at the goal's position, the wheelchair turns
on the spot instead (rotate-to-path, rotate-to-goal). The kernel is :mod:`lad.control.rollout`.

Written for a wheelchair driven from its rear axle, whose front swings wide: the forward-point critics of DWB
(``path_align``, ``goal_align``) and ``path_angle`` are available but off by default, because they pull the
wheelchair round a corner early, and its front then meets the door frame (see ``DWAConfig``).

Example:
    >>> import numpy as np
    >>> from lad.core.geometry import polygon_segments, rectangle, solid_outline
    >>> from lad.world.grid import OccupancyGrid
    >>> from lad.control.failures import ControlStatus
    >>> walls = np.vstack([solid_outline(rectangle(-1.2, -2.2, 9.2, 2.2)),  # a solid block ...
    ...                    polygon_segments(rectangle(-1, -2, 9, 2)[::-1])])  # ... with a room cut out
    >>> room = OccupancyGrid.from_segments(walls)
    >>> limits = DriveLimits(max_linear_speed=1.0, max_reverse_speed=0.5, max_angular_speed=1.0,
    ...                      max_linear_acceleration=0.8, max_angular_acceleration=1.5,
    ...                      footprint=rectangle(-0.3, -0.34, 0.8, 0.34))
    >>> dwa = DWAController(room, limits)
    >>> path = np.array([[0.0, 0.0], [8.0, 0.0]])
    >>> result = dwa.compute(np.zeros((1, 3)), np.zeros((1, 2)), [path], np.array([[8.0, 0.0, 0.0]]))
    >>> result.commands.round(2).tolist(), ControlStatus(int(result.status[0])).name
    ([[0.08, 0.0]], 'OK')
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields

import numpy as np

from lad.control.critics import (
    BUILT_IN,
    CRITIC_REGISTRY,
    CRITICS,
    ROLLOUT_WIDTH,
    Rollout,
    cover_footprint,
    critic_table,
)
from lad.control.failures import raise_for_status
from lad.control.goal_checker import GoalChecker
from lad.control.rollout import (
    back_up_clear,
    dwa_batch,
    first_non_finite,
    pack_params,
    straight_line_clearance,
)
from lad.core.errors import ConfigError, InputError


def _positive(owner: str, name: str, value, *, allow_zero: bool = False, unit: str = "") -> None:
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise ConfigError(owner, name, value, f"a finite number {'>= 0' if allow_zero else '> 0'} {unit}".rstrip())


@dataclass(frozen=True, kw_only=True, eq=False)
class DriveLimits:
    """What the controller may command: speed and acceleration limits, and the footprint it must keep clear.

    Build it from any object with these attributes (a :class:`lad.sim.spec.WheelchairSpec` has them) with
    :meth:`from_spec`, so the control layer needs nothing from the simulator.
    """

    max_linear_speed: float  # [m/s] forward
    max_reverse_speed: float  # [m/s] backwards, positive (0 forbids reversing)
    max_angular_speed: float  # [rad/s] either way
    max_linear_acceleration: float  # [m/s²], also deceleration
    max_angular_acceleration: float  # [rad/s²], also deceleration
    footprint: np.ndarray  # (M, 2) [m] polygon in base_link
    max_wheel_speed: float | None = None  # [m/s] shared: |v| + |w| * wheel_separation / 2 <= it; None: independent
    wheel_separation: float = 0.0  # [m] between the drive wheels (needed with max_wheel_speed)

    def __post_init__(self) -> None:
        for name in ("max_linear_speed", "max_angular_speed", "max_linear_acceleration",
                     "max_angular_acceleration"):
            _positive("DriveLimits", name, getattr(self, name))
        _positive("DriveLimits", "max_reverse_speed", self.max_reverse_speed, allow_zero=True, unit="[m/s]")
        if self.max_wheel_speed is not None:
            _positive("DriveLimits", "max_wheel_speed", self.max_wheel_speed, unit="[m/s]")
            _positive("DriveLimits", "wheel_separation", self.wheel_separation, unit="[m]")
        footprint = np.array(self.footprint, dtype=np.float64)
        if footprint.ndim != 2 or footprint.shape[1] != 2 or len(footprint) < 3 or not np.isfinite(footprint).all():
            raise ConfigError("DriveLimits", "footprint", self.footprint, "a finite (M, 2) polygon, M >= 3 [m]")
        footprint.setflags(write=False)
        object.__setattr__(self, "footprint", footprint)

    @classmethod
    def from_spec(cls, spec) -> DriveLimits:
        """The limits of ``spec``: any object with the five limit attributes and ``footprint`` (and, for wheels
        sharing one speed limit, ``max_wheel_speed`` and ``wheel_separation``)."""
        names = [f.name for f in fields(cls) if f.default is MISSING]
        missing = [n for n in names if not hasattr(spec, n)]
        if missing:
            raise ConfigError("DriveLimits.from_spec", "spec", type(spec).__name__,
                              f"an object with attributes {', '.join(names)}", problem=f"lacks {missing}")
        optional = {f.name: getattr(spec, f.name) for f in fields(cls) if f.default is not MISSING
                    and hasattr(spec, f.name)}
        return cls(**{n: getattr(spec, n) for n in names}, **optional)

    def as_array(self) -> np.ndarray:
        """``(7,)`` ``[max_linear_speed, max_reverse_speed, max_angular_speed, max_linear_acceleration,
        max_angular_acceleration, max_wheel_speed (0: none), half_track]``, the order the kernels (and the
        simulator's dynamics) take (:data:`lad.core.kinematics.N_LIMITS`)."""
        return np.array([self.max_linear_speed, self.max_reverse_speed, self.max_angular_speed,
                         self.max_linear_acceleration, self.max_angular_acceleration, self.max_wheel_speed or 0.0,
                         0.5 * self.wheel_separation])


@dataclass(frozen=True, kw_only=True)
class DWAConfig:
    """Sampling, rollout and critic weights of :class:`DWAController`.

    Each weight multiplies the critic of the same name in :mod:`lad.control.critics`; 0 switches it off. The
    defaults were tuned on ARTA (1.10 x 0.68 m, base_link at the rear axle) in the built-in courses: 5 x 11
    samples and 0.15 s steps (7 x 13 and 0.1 s cost twice as much and drive no better); the forward-point
    critics are off (they cut corners, see the module docstring).
    """

    control_period: float = 0.1  # [s] between two compute() calls: the dynamic window's time span
    sim_time: float = 1.7  # [s] rollout horizon
    sim_dt: float = 0.15  # [s] rollout step after the first control period
    linear_samples: int = 5  # samples across the window's linear range
    angular_samples: int = 11  # samples across the window's angular range
    clearance_margin: float = 0.05  # [m] a footprint closer to an obstacle than this is in collision
    clearance_influence: float = 0.3  # [m] beyond margin + this, clearance costs nothing
    footprint_circle_excess: float = 0.02  # [m] how much wider the covering circles may make the footprint
    footprint_circle_rows: int = 2  # rows of covering circles along the footprint's long axis
    forward_point_distance: float = 0.4  # [m] ahead of the last pose, for path_align and goal_align
    path_angle_lookahead: float = 0.5  # [m] along the path from a pose's projection, for path_angle
    path_lookahead: float = 3.0  # [m] of path ahead of the wheelchair the critics measure against
    path_resolution: float = 0.2  # [m] the local path is resampled at this spacing
    rotate_to_goal_distance: float = 0.2  # [m] within this of the goal, only rotate towards its heading
    approach_deceleration: float = 0.7  # fraction of the deceleration limit planned for bends and the goal
    corner_angular_speed: float = 0.5  # [rad/s] take the path's bends slowly enough to turn at this rate
    rotate_to_path_angle: float = 0.8  # [rad] facing farther than this from the path ahead, turn on the spot
    path_align: float = 0.0  # weight of the forward point's distance from the path [1/m]
    path_dist: float = 1.0  # weight of the middle and last poses' distance from the path [1/m]
    goal_dist: float = 3.0  # weight of the distance to go [1/m]
    goal_align: float = 0.0  # weight of the forward point's distance to go [1/m]
    path_angle: float = 0.0  # weight of the heading error towards the path ahead [1/rad]
    footprint_clearance: float = 0.5  # weight of the obstacle cost in [0, 1]
    oscillation: float = 0.3  # weight per reversed axis
    prefer_forward: float = 2.0  # weight of the reverse-speed fraction
    rotate_to_goal: float = 1.0  # weight of the heading error where a turn on the spot stops [1/rad]
    #: weights of critics registered beyond the built-in ones (lad.control.critics.register_critic), by name:
    #: a mapping, kept as ``((name, weight), ...)``
    critics: Mapping[str, float] | tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        for name in ("control_period", "sim_time", "sim_dt", "clearance_influence", "forward_point_distance",
                     "path_angle_lookahead", "path_lookahead", "path_resolution", "corner_angular_speed"):
            _positive("DWAConfig", name, getattr(self, name))
        for name in ("clearance_margin", "footprint_circle_excess", "rotate_to_goal_distance", *CRITICS):
            _positive("DWAConfig", name, getattr(self, name), allow_zero=True)
        for name in ("linear_samples", "angular_samples", "footprint_circle_rows"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 1 <= value <= 101:
                raise ConfigError("DWAConfig", name, value, "an integer in [1, 101]")
        if not (isinstance(self.rotate_to_path_angle, (int, float)) and 0.0 < self.rotate_to_path_angle <= math.pi):
            raise ConfigError("DWAConfig", "rotate_to_path_angle", self.rotate_to_path_angle,
                              "an angle in (0, pi] [rad] (pi never turns on the spot)")
        if not 0.1 <= self.approach_deceleration <= 1.0:
            raise ConfigError("DWAConfig", "approach_deceleration", self.approach_deceleration,
                              "a fraction in [0.1, 1] of max_linear_acceleration")
        if self.sim_time < self.control_period:
            raise ConfigError("DWAConfig", "sim_time", self.sim_time,
                              f"at least control_period = {self.control_period} s")
        try:
            pairs = tuple((name, weight) for name, weight in dict(self.critics).items())
        except (TypeError, ValueError):
            raise ConfigError("DWAConfig", "critics", self.critics,
                              "a mapping of registered critic names to weights") from None
        for name, weight in pairs:
            if name in CRITICS:
                raise ConfigError("DWAConfig", f"critics[{name!r}]", weight,
                                  f"a critic beyond the built-in ones; weight {name!r} with DWAConfig({name}=...)")
            CRITIC_REGISTRY.get(name)  # raises NotFoundError listing the registered critics
            _positive("DWAConfig", f"critics[{name!r}]", weight, allow_zero=True)
        object.__setattr__(self, "critics", pairs)

    @property
    def critic_names(self) -> tuple[str, ...]:
        """Every critic the controller sums: the built-in ones (:data:`lad.control.critics.CRITICS`), then the
        registered ones of :attr:`critics`."""
        return CRITICS + tuple(name for name, _ in self.critics)

    @property
    def weights(self) -> np.ndarray:
        """``(C,)`` the critics' weights in the order of :attr:`critic_names`."""
        return np.array([getattr(self, name) for name in CRITICS] + [w for _, w in self.critics], dtype=np.float64)


@functools.cache
def result_dtype(n_critics: int) -> np.dtype:
    """The record of one wheelchair's :class:`DWAResult` with ``n_critics`` critics: what the kernel fills, one
    element per wheelchair (the fields as in :class:`DWAResult`)."""
    return np.dtype([
        ("commands", np.float64, (2,)),  # [m/s, rad/s]
        ("status", np.int8),
        ("cost", np.float64),
        ("critic_costs", np.float64, (n_critics,)),
        ("clearance", np.float64),  # [m]
        ("distance_to_goal", np.float64),  # [m]
        ("admissible", np.int64),
        ("mode", np.int8),
        ("rollouts", np.float64, (ROLLOUT_WIDTH,)),
    ], align=True)


@dataclass(frozen=True, eq=False)
class DWAResult:
    """What one :meth:`DWAController.compute` call decided, per wheelchair.

    ``critic_costs`` is the debrief: each critic's unweighted cost for the chosen rollout (nan when no rollout
    was admissible or the wheelchair had arrived). A result made by :meth:`empty` (as :meth:`DWAController.compute`
    makes them) also has ``table``, the ``(B,)`` :func:`result_dtype` records the kernel fills, whose fields the
    arrays are views of.
    """

    commands: np.ndarray  # (B, 2) [m/s, rad/s]
    status: np.ndarray  # (B,) int8 ControlStatus codes
    cost: np.ndarray  # (B,) total weighted cost of the chosen rollout (inf if none was admissible)
    critic_costs: np.ndarray  # (B, C) unweighted cost of each critic for the chosen rollout
    clearance: np.ndarray  # (B,) [m] the footprint's current clearance (conservative; < 0 touching)
    distance_to_goal: np.ndarray  # (B,) [m] to the path, then along it to its end
    admissible: np.ndarray  # (B,) int number of admissible rollouts
    mode: np.ndarray  # (B,) int8: 0 follow the path, 1 turn on the spot to the path, 2 to the goal, 3 stopped
    #   (3 with status OK: at rest and choosing to stay at rest short of the goal, a dead end until the path
    #   changes; with ARRIVED or NO_VALID_CONTROL: braking), 4 turning on the spot where neither way round
    #   is clear (the turn will stop part-way; see lad.control.rollout.MODE_TURN_BLOCKED)
    rollouts: np.ndarray = field(repr=False)  # (B, R) the chosen sample as the critics scored it, the fields of
    #   lad.control.critics.Rollout in order (nan when none was chosen); see rollout()
    weights: np.ndarray = field(repr=False)  # (C,) the weights the costs were summed with
    critic_names: tuple[str, ...] = CRITICS

    @classmethod
    def empty(cls, batch_size: int, weights: np.ndarray, names: tuple[str, ...] = CRITICS) -> DWAResult:
        """A result of ``batch_size`` wheelchairs with zeroed arrays, for the kernel to fill; ``names`` are the
        critics of ``weights (C,)`` (``DWAConfig.critic_names``)."""
        table = np.zeros(batch_size, result_dtype(len(weights)))
        views = (table[name] for name in ("commands", "status", "cost", "critic_costs", "clearance",
                                          "distance_to_goal", "admissible", "mode", "rollouts"))
        result = cls(*views, weights, tuple(names))
        object.__setattr__(result, "table", table)  # (not a field: the fields are its views)
        return result

    def debrief(self, index: int = 0) -> dict[str, float]:
        """Weighted cost of each critic for wheelchair ``index``'s chosen rollout, by critic name."""
        rows = zip(self.critic_names, self.weights, self.critic_costs[index], strict=True)
        return {name: float(weight * cost) for name, weight, cost in rows}

    def rollout(self, index: int = 0) -> Rollout | None:
        """Wheelchair ``index``'s chosen sample as the critics scored it (None when none was chosen): calling
        each critic's score on it with its parameters gives that critic's ``critic_costs``."""
        row = self.rollouts[index]
        return None if np.isnan(row[0]) else Rollout.from_row(row)


class DWAController:
    """A batched DWA local controller: a weighted sum of named critics over admissible rollouts.

    Lifecycle of one :meth:`compute` call, for each wheelchair (one numba kernel does all of it):

    1. **prepare** — project the pose on its path and resample the next ``path_lookahead`` metres of it (with
       an extension past the goal when the goal is that close); decide the mode: *arrived* (the goal checker
       is satisfied: brake, status ARRIVED), *turn to the goal* (within ``rotate_to_goal_distance`` of the
       goal's position), *turn to the path* (facing more than ``rotate_to_path_angle`` away from the point
       ``path_angle_lookahead`` ahead on the path, or still turning towards it) or *follow the path*; compute
       the dynamic window from the measured velocity and the acceleration limits, capped by the path's speed
       limit (bends and goal) when following.
    2. **score** — for every (v, ω) sample of the window, roll it out (the first control period ramps from the
       measured velocity, the rest holds the sample; a turn on the spot brakes to a stop) checking the
       footprint's covering circles against the distance field; reject it when the footprint would come
       within ``clearance_margin`` of an obstacle before the wheelchair could stop (or, already closer, would
       get any closer); otherwise sum ``weight * cost`` over the critics, scoring the last pose before any
       contact. When no turn on the spot brings the heading closer to its target, the path is followed.
    3. **debrief** — command the cheapest admissible sample and record each critic's cost for it; with none
       admissible, brake as hard as allowed and report NO_VALID_CONTROL (a recovery's cue).

    Args:
        grid: the occupancy grid whose distance field is the obstacle model.
        limits: speed and acceleration limits and the footprint.
        config: sampling, rollout and weights; defaults to :class:`DWAConfig`'s.
        goal_checker: decides arrival; its ``xy_tolerance`` must exceed ``config.rotate_to_goal_distance``.
    """

    def __init__(self, grid, limits: DriveLimits, config: DWAConfig | None = None, *,
                 goal_checker: GoalChecker | None = None):
        self.grid = grid
        self.limits = limits
        self.config = config or DWAConfig()
        self.goal_checker = goal_checker or GoalChecker()
        cfg = self.config
        if cfg.rotate_to_goal_distance >= self.goal_checker.xy_tolerance:
            raise ConfigError("DWAConfig", "rotate_to_goal_distance", cfg.rotate_to_goal_distance,
                              f"less than the goal checker's xy_tolerance = {self.goal_checker.xy_tolerance} m")
        self.circles = cover_footprint(limits.footprint, cfg.footprint_circle_excess,
                                       cfg.footprint_circle_rows)  # (n, 3) [x, y, radius] in base_link
        self._field = np.ascontiguousarray(grid.distance_field, dtype=np.float64)  # (H, W) [m]
        origin = grid.origin
        self._frame = np.array([origin.x, origin.y, math.cos(origin.yaw), math.sin(origin.yaw), origin.yaw])
        self._grid_params = np.array([1.0 / grid.resolution, grid.resolution * math.sqrt(0.5)])
        self._limits = limits.as_array()
        self._params = pack_params(cfg, self.goal_checker, max(limits.max_linear_speed, limits.max_reverse_speed))
        self._weights = cfg.weights
        # Which critics the kernel sums, with their weights and parameters: the table's type names them.
        critics = [*BUILT_IN, *(CRITIC_REGISTRY.get(name) for name, _ in cfg.critics)]
        self._critics = critic_table(critics, self._weights, cfg, limits)
        self._grid = (self._field, self._frame, self._grid_params, self.circles)

    def compute(self, poses, velocities, paths, goals, *, out: DWAResult | None = None) -> DWAResult:
        """Velocity commands for a batch of wheelchairs.

        Args:
            poses: ``(B, 3)`` [m, m, rad] base_link in the map frame.
            velocities: ``(B, 2)`` [m/s, rad/s] measured (odometry) velocities.
            paths: B arrays ``(K, 2)`` [m] of map-frame waypoints ending at the goal (a planner's output);
                an empty path stands for the straight line to the goal.
            goals: ``(B, 3)`` [m, m, rad] goal poses.
            out: the result of an earlier call with the same B, to overwrite instead of allocating a new one
                (for a caller that is done with it, such as a driver that reads it within its tick).

        Returns:
            The commands, status codes and debrief (``out`` itself when given). Failures are status codes,
            never exceptions.
        """
        poses, velocities, goals = _rows(poses, 3), _rows(velocities, 2), _rows(goals, 3)
        b = len(poses)
        if len(velocities) != b or len(goals) != b or len(paths) != b:
            raise InputError("DWAController.compute", "batch", (b, len(velocities), len(paths), len(goals)),
                             "poses (B, 3), velocities (B, 2), B paths and goals (B, 3) with the same B")
        if out is not None and len(out.commands) != b:
            raise InputError("DWAController.compute", "out", f"a result of {len(out.commands)} wheelchairs",
                             f"a result of the same batch size B = {b}, or None")
        if out is not None and not hasattr(out, "table"):
            raise InputError("DWAController.compute", "out", "a DWAResult made field by field",
                             "a result of DWAResult.empty or of an earlier compute, or None")
        try:
            path_xy, path_start = _stack_paths(paths, goals)
        except InputError:
            _check_finite(poses, velocities, goals, first_non_finite(poses, velocities, goals))  # reported first
            raise
        result = DWAResult.empty(b, self._weights, self.config.critic_names) if out is None else out
        # The kernel checks the rows are finite before it writes anything (one kernel call less a tick).
        bad = dwa_batch(poses, velocities, path_xy, path_start, goals, self._grid, self._limits, self._params,
                        self._critics, result.table)
        if bad >= 0:
            _check_finite(poses, velocities, goals, bad)
        return result

    def clearance(self, poses) -> np.ndarray:
        """``(B,)`` [m] the footprint's clearance at ``poses (B, 3)`` (conservative; negative when touching)."""
        poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
        return straight_line_clearance(poses, 0.0, 1.0, self._field, self._frame, self._grid_params, self.circles)

    @property
    def obstacle_model(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]:
        """``(field, frame, grid_params, circles, resolution, clearance_margin)``: what the rollout kernels take
        to check the footprint (e.g. :func:`lad.control.rollout.back_up_clear` inside a caller's kernel)."""
        return (self._field, self._frame, self._grid_params, self.circles, float(self.grid.resolution),
                float(self.config.clearance_margin))

    def can_back_up(self, poses, distance: float) -> np.ndarray:
        """``(B,)`` bool: whether backing ``poses (B, 3)`` up straight by ``distance`` [m] keeps clear.

        The rule the rollouts follow: the footprint must stay ``clearance_margin`` clear, or, when it already
        is closer than that, get no closer. An escape recovery asks this before (and while) reversing, so a
        wheelchair with a wall behind it does not back into it.
        """
        poses = np.ascontiguousarray(poses, dtype=np.float64).reshape(-1, 3)
        return back_up_clear(poses, float(distance), float(self.grid.resolution), float(self.config.clearance_margin),
                             self._field, self._frame, self._grid_params, self.circles)

    def compute_one(self, pose, velocity, path, goal) -> np.ndarray:
        """The command ``(2,)`` [m/s, rad/s] for one wheelchair; raises instead of reporting a failure.

        Raises:
            NoValidControl: no sample of the dynamic window is admissible.
        """
        result = self.compute(np.reshape(pose, (1, 3)), np.reshape(velocity, (1, 2)), [np.asarray(path)],
                              np.reshape(goal, (1, 3)))
        raise_for_status(result.status, pose=np.reshape(pose, (1, 3)))
        return result.commands[0]


def _check_finite(poses: np.ndarray, velocities: np.ndarray, goals: np.ndarray, bad: int) -> None:
    """Raise for row ``bad`` (from :func:`~lad.control.rollout.first_non_finite`), if it is one (>= 0)."""
    if bad >= 0:
        raise InputError("DWAController.compute", f"row {bad}",
                         (poses[bad].tolist(), velocities[bad].tolist(), goals[bad].tolist()),
                         "finite poses [x, y, yaw], velocities [v, w] and goals [x, y, yaw]")


_FLOAT64 = np.dtype(np.float64)  # ``dtype == _FLOAT64`` costs half of ``dtype == np.float64`` (no conversion)


def _rows(array, width: int) -> np.ndarray:
    """``array`` as C-contiguous float64 ``(B, width)`` (itself when it already is: this runs every tick)."""
    array = np.ascontiguousarray(array, _FLOAT64)  # (no copy when it already is, cheaper than checking first)
    return array if array.ndim == 2 and array.shape[1] == width else array.reshape(-1, width)


_ONE_PATH = np.array([0, 0], dtype=np.int64)


def _stack_paths(paths, goals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The paths as one ``(sum K, 2)`` array and ``(B + 1,)`` row offsets; an empty path becomes its goal."""
    if len(paths) == 1:  # one wheelchair, a plan as the planner makes it: no copies
        path = np.ascontiguousarray(paths[0], _FLOAT64)  # (no copy when it already is, cheaper than checking)
        shape = path.shape
        if len(shape) == 2 and shape[1] == 2 and shape[0]:
            offsets = _ONE_PATH.copy()
            offsets[1] = shape[0]
            return path, offsets
    arrays = []
    for b, path in enumerate(paths):
        path = np.asarray(path, dtype=np.float64)
        if path.size == 0:
            path = goals[b, :2].reshape(1, 2)
        elif path.ndim != 2 or path.shape[1] != 2:
            raise InputError("DWAController.compute", f"paths[{b}]", path.shape, "a (K, 2) array of waypoints [m]")
        arrays.append(path)
    if len(arrays) == 1:
        return np.ascontiguousarray(arrays[0]), np.array([0, len(arrays[0])], dtype=np.int64)
    offsets = np.zeros(len(arrays) + 1, dtype=np.int64)
    np.cumsum([len(a) for a in arrays], out=offsets[1:])
    return np.concatenate(arrays), offsets
