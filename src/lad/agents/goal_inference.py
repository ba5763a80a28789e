"""Goal inference as a remote assistant does it (thesis §3.3–3.4): from the map and the paired stick only.

The assistant at the base station sees the wheelchair on the map and feels the driver's stick through the
haptically paired joystick (thesis §3.2; "even when asking for help, the driver's commands are still
transmitted to the assistant, being used to inform them of the driver's intention", §4.1.3). It never sees
the driver's goal or intended command. It is a Bayesian observer over the candidate goals (the course's goals,
which the assistant's map shows, with their positions and headings), filtered tick by tick:

- **prior**: uniform over the candidates at the start and at the start of every leg (the assistant knows
  nothing of the driver's schedule; the thesis' study drew each trial's goal at random, §3.4.1), without the
  goal just reached.
- **goals persist** (the filter's prediction step): a driver keeps a goal for a leg; each tick, with the
  probability ``dt / memory``, they may have changed their mind to any goal of the prior. This bounds how sure
  the observer gets and lets a wrong lead be undone in seconds once the evidence turns.
- **map, progress**: a Boltzmann-rational driver makes progress along the cost-to-go ``V_g`` [m] of its goal
  (Dragan & Srinivasa's goal inference). The point where the odometry carries the chair in ``motion_horizon``
  seconds moves down ``V_g``; the log-likelihood gains ``beta_motion`` per metre of that progress.
- **map, heading**: turning towards the way to a goal is evidence for it as moving along it is: the
  log-likelihood gains ``beta_heading`` per unit of the change of ``cos(yaw - bearing_g)``, with ``bearing_g``
  the direction of the point ``heading_lookahead`` down ``V_g`` (it sees a turn on the spot, which moves no
  look-ahead point).
- **map, approach**: a driver reaching a goal slows down and stops at its pose, facing its heading (the
  thesis' drivers were told to approach the goals at a right angle, §3.4.1). While the chair is within
  ``approach_radius`` (along ``V_g``) of a goal and slower than ``approach_speed``, the goal's log-likelihood
  gains ``beta_approach`` per second, weighed by how near (1 at the goal, 0 at the radius), how slow and how
  well the chair faces the goal's heading (``(1 + cos)/2``).
- **haptic**: where the driver's stick, averaged over ``stick_window`` seconds, would carry the chair in
  ``stick_horizon`` seconds: ``beta_haptic * (V_g(x) - V_g(x_stick))``, the intention ahead of the motion,
  weighed once (it is a look at the intention of this moment, not evidence that adds up tick by tick).

Motion the assistant caused itself is no evidence of the driver's goal: each tick's map evidence is weighed by
the driver's share of the steering (``driver_share``). Backing up (an escape, a maneuver) says where the chair
cannot go, not where the driver is going: no progress or heading evidence from it.

When the chair stops at a goal's pose (within ``arrival_radius`` and ``arrival_yaw``) the driver has reached it:
the belief restarts from the prior, and that goal is not where the driver goes next until the chair has left it
(by ``here_radius``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy import ndimage

from lad.control.planner import Planner, PlannerConfig
from lad.core.errors import ConfigError
from lad.core.kinematics import wrap_angle
from lad.world.course import Course
from lad.world.grid import cell_at


@dataclass(frozen=True, kw_only=True)
class GoalInferenceConfig:
    """The cues' weights and the assistant's expectation of how long a driver keeps a goal.

    Defaults: ``beta_motion``, ``motion_horizon``, ``beta_haptic``, ``stick_window`` and ``stick_horizon`` are the
    study's simulated participant's (:class:`lad.evaluate.study.participant.ParticipantConfig`, whose map +
    haptic accuracy is compared with the thesis' people in §3.4); ``beta_heading`` weighs a turn from facing away
    from a goal's way to facing it (a change of 2 in the cosine) as 2 m of progress towards it (judgement: the
    same rationality as the map's); the approach cue's radius, speed and weight, ``memory`` and the radii are
    judgements (developed on the validation and training courses' study drives,
    docs/investigations/remote-assistant.md); the arrival speeds are the goal checker's
    (:class:`lad.control.goal_checker.GoalChecker`).
    """

    beta_motion: float = 1.0  # [1/m] log-likelihood per metre of progress along a goal's cost-to-go
    motion_horizon: float = 1.0  # [s] look-ahead of the odometry's motion
    beta_heading: float = 1.0  # [-] log-likelihood per unit change of cos(yaw - bearing of the way to the goal)
    heading_lookahead: float = 1.0  # [m] the bearing of the way is to the point this far down V_g
    beta_approach: float = 2.0  # [1/s] log-likelihood per second of standing at a goal's pose, facing its heading
    approach_radius: float = 1.0  # [m] along V_g: nearer than this the chair may be arriving at the goal
    approach_speed: float = 0.3  # [m/s] slower than this the chair may be arriving (weight 1 at rest, 0 here)
    beta_haptic: float = 1.0  # [1/m] weight of the stick's implied progress
    stick_window: float = 1.0  # [s] time constant of the stick's average
    stick_horizon: float = 1.5  # [s] where the averaged stick carries the chair
    memory: float = 20.0  # [s] how long the observer expects a driver to keep a goal (a leg lasts 20-60 s)
    here_radius: float = 1.0  # [m] a goal just reached is not the next one until the chair is this far from it
    arrival_radius: float = 0.4  # [m] at a goal's position within this ...
    arrival_yaw: float = 0.5  # [rad] ... and its heading within this ...
    arrival_speed: float = 0.05  # [m/s] ... and slower than this ...
    arrival_turn_rate: float = 0.1  # [rad/s] ... and turning slower than this (stopped): the driver has reached it
    forward_speed: float = 0.05  # [m/s] motion and sticks slower than this forwards are no evidence (judgement)

    def __post_init__(self) -> None:
        for name in ("beta_motion", "motion_horizon", "beta_heading", "heading_lookahead", "beta_approach",
                     "beta_haptic", "stick_window", "stick_horizon", "here_radius", "arrival_radius", "arrival_yaw",
                     "arrival_speed", "arrival_turn_rate", "forward_speed"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError("GoalInferenceConfig", name, value, "a finite number >= 0")
        for name in ("memory", "approach_radius", "approach_speed"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError("GoalInferenceConfig", name, value, "a finite number > 0")


def predict_poses(poses: np.ndarray, twists: np.ndarray, horizon: float, steps: int = 10) -> np.ndarray:
    """Poses ``(B, 3)`` [m, m, rad] after driving ``twists (B, 2)`` [m/s, rad/s] for ``horizon`` [s] from ``poses
    (B, 3)`` (unicycle, ``steps`` Euler steps; the heading is not wrapped)."""
    x, y, yaw = poses[:, 0].copy(), poses[:, 1].copy(), poses[:, 2].copy()
    dt = horizon / steps
    for _ in range(steps):
        x += twists[:, 0] * np.cos(yaw) * dt
        y += twists[:, 0] * np.sin(yaw) * dt
        yaw += twists[:, 1] * dt
    return np.stack([x, y, yaw], axis=1)


def predict_positions(poses: np.ndarray, twists: np.ndarray, horizon: float, steps: int = 10) -> np.ndarray:
    """Positions ``(B, 2)`` [m] after driving ``twists (B, 2)`` [m/s, rad/s] for ``horizon`` [s] from ``poses
    (B, 3)`` (:func:`predict_poses`' positions)."""
    return predict_poses(poses, twists, horizon, steps)[:, :2]


@nb.njit(cache=True)
def descend_fields(values, goal_xy, xy, frame, steps, step):
    """Each start of ``xy (N, 2)`` [m] walked ``steps`` times ``step`` [m] down each field of ``values (G, H, W)``
    [m] (the unit central-difference gradient, two cells apart; never past the field's goal ``goal_xy (G, 2)``):
    ``(N, G, 2)`` [m]. ``frame``: the grid's ``[origin x, origin y, cos yaw, sin yaw, resolution]``; a point off
    the grid reads the nearest edge cell (as :meth:`CandidateFields.at`)."""
    ox, oy, c, s, resolution = frame[0], frame[1], frame[2], frame[3], frame[4]
    _, height, width = values.shape
    out = np.empty((xy.shape[0], goal_xy.shape[0], 2))
    for n in range(xy.shape[0]):
        for g in range(goal_xy.shape[0]):
            x, y = xy[n, 0], xy[n, 1]
            for _ in range(steps):
                east = _field_at(values, g, x + resolution, y + 0.0, ox, oy, c, s, resolution, height, width)
                west = _field_at(values, g, x - resolution, y - 0.0, ox, oy, c, s, resolution, height, width)
                north = _field_at(values, g, x + 0.0, y + resolution, ox, oy, c, s, resolution, height, width)
                south = _field_at(values, g, x - 0.0, y - resolution, ox, oy, c, s, resolution, height, width)
                dx, dy = east - west, north - south
                norm = math.sqrt(dx * dx + dy * dy)
                mx, my = (-dx / norm, -dy / norm) if norm > 1e-12 else (0.0, 0.0)
                lx, ly = goal_xy[g, 0] - x, goal_xy[g, 1] - y
                length = min(step, math.sqrt(lx * lx + ly * ly))
                x, y = x + mx * length, y + my * length
            out[n, g, 0], out[n, g, 1] = x, y
    return out


@nb.njit(cache=True, inline="always")
def _field_at(values, g, x, y, ox, oy, c, s, resolution, height, width):
    """``values[g]`` at the map point ``(x, y)`` [m], the nearest edge cell off the grid."""
    row, col, _ = cell_at(x, y, ox, oy, c, s, resolution, height, width)
    return values[g, row, col]


class CandidateFields:
    """Geodesic cost-to-go ``V_g`` [m] of candidate goals for a footprint, defined on every cell of the grid.

    The planner's wavefront with ``cost_weight=0`` (metres of travel around the obstacles); cells from which a
    goal cannot be reached take the nearest reachable cell's value plus the distance to it, so that a pose
    brushing a wall still reads sensibly.

    Args:
        course: the course.
        goals: the candidate goal ids.
        footprint: ``(M, 2)`` [m] the wheelchair's outline (the planner's inflation).
    """

    def __init__(self, course: Course, goals: Sequence[int], footprint: np.ndarray):
        planner = Planner(course.grid, footprint, PlannerConfig(cost_weight=0.0))
        self.grid = course.grid
        self.goal_ids = np.array([int(g) for g in goals])  # (G,)
        self.goal_poses = np.array([course.goals[int(g)].as_array() for g in self.goal_ids])  # (G, 3)
        fields = []
        for pose in self.goal_poses:
            values = np.array(planner.goal_field(pose).values)
            bad = ~np.isfinite(values)
            if bad.any():
                dist, (ri, ci) = ndimage.distance_transform_edt(bad, return_indices=True)
                values = values[ri, ci] + dist * self.grid.resolution
            fields.append(values)
        self.values = np.stack(fields)  # (G, H, W) [m]

    def at(self, xy: np.ndarray) -> np.ndarray:
        """``V_g`` at map points ``(N, 2)``: ``(N, G)`` [m] (off the grid: the nearest edge cell)."""
        cr = self.grid.map_to_grid(np.asarray(xy, dtype=np.float64).reshape(-1, 2))  # (N, 2) (col, row)
        _, h, w = self.values.shape
        cols = np.clip(np.floor(cr[:, 0]).astype(np.int64), 0, w - 1)
        rows = np.clip(np.floor(cr[:, 1]).astype(np.int64), 0, h - 1)
        return self.values[:, rows, cols].T

    def ahead(self, xy: np.ndarray, distance: float, step: float = 0.25) -> np.ndarray:
        """The points ``distance`` [m] down each goal's field from ``xy (N, 2)``: ``(N, G, 2)`` [m] (the way to
        each goal, as far as ``distance``; never past the goal). Steps of ``step`` [m] against each field's
        central-difference gradient (:func:`descend_fields`)."""
        xy = np.ascontiguousarray(np.asarray(xy, dtype=np.float64).reshape(-1, 2))
        origin = self.grid.origin
        frame = np.array([origin.x, origin.y, np.cos(origin.yaw), np.sin(origin.yaw), self.grid.resolution])
        return descend_fields(self.values, np.ascontiguousarray(self.goal_poses[:, :2]), xy, frame,
                              int(round(distance / step)), float(step))


class GoalInference:
    """A batch of beliefs over the candidate goals, filtered one tick at a time (see the module docstring).

    Attributes (``(B, G)``, over ``fields.goal_ids``): ``posterior`` (the belief with this tick's stick),
    ``filtered`` (the belief from the map evidence so far, which the next tick starts from).

    Args:
        fields: the candidate goals' cost-to-go fields.
        config: the cues' weights and how long a goal persists.
        dt: [s] the tick.
    """

    def __init__(self, fields: CandidateFields, config: GoalInferenceConfig | None = None, dt: float = 0.1):
        if not dt > 0:
            raise ConfigError("GoalInference", "dt", dt, "a positive tick [s]")
        self.fields, self.config, self.dt = fields, config or GoalInferenceConfig(), float(dt)
        self.reset(0)

    @property
    def n_goals(self) -> int:
        """G."""
        return len(self.fields.goal_ids)

    def reset(self, batch_size: int) -> None:
        """Beliefs at the prior (uniform) for ``batch_size`` wheelchairs."""
        g = self.n_goals
        self.filtered = np.full((batch_size, g), 1.0 / max(g, 1))  # (B, G)
        self.haptic = np.zeros((batch_size, g))  # (B, G) this tick's stick evidence
        self.posterior = self.filtered.copy()  # (B, G)
        self._ahead: np.ndarray | None = None  # (B, G) V_g at the last tick's look-ahead point
        self._facing: np.ndarray | None = None  # (B, G) cos(yaw - bearing of each goal's way) last tick
        self._stick: np.ndarray | None = None  # (B, 2) the averaged stick
        self._at_goal = np.zeros((batch_size, g), dtype=bool)  # (B, G) standing at the goal's pose
        self._left = np.zeros((batch_size, g), dtype=bool)  # (B, G) the goal just reached, until the chair leaves

    def prior(self) -> np.ndarray:
        """``(B, G)`` the prior of a leg: uniform over the goals but the one just reached."""
        allowed = ~self._left
        count = allowed.sum(axis=1, keepdims=True)
        return np.where(count > 0, allowed / np.maximum(count, 1), 1.0 / max(self.n_goals, 1))

    def facing(self, poses: np.ndarray) -> np.ndarray:
        """``(B, G)`` the cosine of the angle between the heading of ``poses (B, 3)`` and the way to each goal
        (the point ``heading_lookahead`` down ``V_g``; 1 where that point is the chair's own position)."""
        points = self.fields.ahead(poses[:, :2], self.config.heading_lookahead)  # (B, G, 2)
        offsets = points - poses[:, None, :2]
        bearing = np.arctan2(offsets[..., 1], offsets[..., 0])
        there = np.hypot(offsets[..., 0], offsets[..., 1]) < 1e-6
        return np.where(there, 1.0, np.cos(poses[:, 2:3] - bearing))

    def evidence(self, poses: np.ndarray, velocities: np.ndarray, driver_share: np.ndarray) -> np.ndarray:
        """``(B, G)`` this tick's map log-likelihoods (progress, heading, approach), weighed by the driver's
        share of the steering ``(B,)``; updates the look-ahead points and headings it compares with."""
        cfg, fields = self.config, self.fields
        ahead = fields.at(predict_positions(poses, velocities, cfg.motion_horizon))  # (B, G)
        facing = self.facing(poses) if cfg.beta_heading > 0 else np.zeros_like(ahead)
        loglik = np.zeros_like(ahead)
        if self._ahead is not None:
            forward = (velocities[:, 0] > cfg.forward_speed)[:, None]
            loglik += cfg.beta_motion * np.where(forward, self._ahead - ahead, 0.0)
            # A turn is evidence whichever way the chair then goes, but not while it backs up.
            loglik += cfg.beta_heading * np.where(velocities[:, :1] >= -cfg.forward_speed, facing - self._facing,
                                                  0.0)
        self._ahead, self._facing = ahead, facing
        if cfg.beta_approach > 0:
            near = np.clip(1.0 - fields.at(poses[:, :2]) / cfg.approach_radius, 0.0, 1.0)  # (B, G)
            slow = np.clip(1.0 - np.abs(velocities[:, 0]) / cfg.approach_speed, 0.0, 1.0)[:, None]
            aligned = 0.5 * (1.0 + np.cos(poses[:, 2:3] - fields.goal_poses[None, :, 2]))
            loglik += cfg.beta_approach * self.dt * near * slow * aligned
        return driver_share[:, None] * loglik

    def update(self, poses: np.ndarray, velocities: np.ndarray, stick_twists: np.ndarray | None,
               driver_share: np.ndarray | float = 1.0) -> np.ndarray:
        """One tick's evidence; returns the posterior ``(B, G)`` over ``fields.goal_ids``.

        Args:
            poses: ``(B, 3)`` [m, m, rad] the chair on the map.
            velocities: ``(B, 2)`` [m/s, rad/s] odometry.
            stick_twists: ``(B, 2)`` [m/s, rad/s] the driver's stick as a twist (``joystick_to_twist`` of the
                stick the paired joystick feels), or ``None`` without the haptic cue.
            driver_share: ``(B,)`` or one number in [0, 1]: how much of the last tick's motion the driver
                steered (1: the driver alone; 0: the assistant).
        """
        cfg, fields = self.config, self.fields
        poses, velocities = np.asarray(poses, dtype=np.float64), np.asarray(velocities, dtype=np.float64)
        share = np.broadcast_to(np.asarray(driver_share, dtype=np.float64), (len(poses),))
        offsets = poses[:, None, :2] - fields.goal_poses[None, :, :2]  # (B, G, 2)
        distance = np.hypot(offsets[..., 0], offsets[..., 1])
        yaw_error = np.abs(wrap_angle(poses[:, None, 2] - fields.goal_poses[None, :, 2]))
        # A chair still moving or turning near a goal is arriving, not there yet: only a stop at the goal's pose
        # (what an observer sees, and what the goal checker itself requires) ends the leg.
        stopped = (np.abs(velocities[:, 0]) < cfg.arrival_speed) & (np.abs(velocities[:, 1]) < cfg.arrival_turn_rate)
        at_goal = (distance < cfg.arrival_radius) & (yaw_error < cfg.arrival_yaw) & stopped[:, None]
        arrived = at_goal & ~self._at_goal  # (B, G) reached this tick: a new leg begins, to another goal
        reached = arrived.any(axis=1)
        self._left = np.where(reached[:, None], arrived, self._left & (distance < cfg.here_radius))
        self._at_goal = at_goal
        prior = self.prior()
        # Prediction: the goal persists, or (probability dt / memory) the driver has changed their mind.
        switch = 1.0 - math.exp(-self.dt / cfg.memory)
        predicted = np.where(reached[:, None], prior, (1.0 - switch) * self.filtered + switch * prior)
        loglik = self.evidence(poses, velocities, share)
        self.filtered = _normalised(predicted, loglik, self._left)
        if stick_twists is not None and cfg.beta_haptic > 0:
            a = 1.0 - math.exp(-self.dt / cfg.stick_window) if cfg.stick_window > 0 else 1.0
            twists = np.asarray(stick_twists, dtype=np.float64)
            self._stick = twists.copy() if self._stick is None else self._stick + a * (twists - self._stick)
            reach = fields.at(predict_positions(poses, self._stick, cfg.stick_horizon))
            pushing = (self._stick[:, 0] > cfg.forward_speed)[:, None]
            self.haptic = np.where(pushing, cfg.beta_haptic * (fields.at(poses[:, :2]) - reach), 0.0)
        self.posterior = _normalised(self.filtered, self.haptic, self._left)
        return self.posterior


def _normalised(belief: np.ndarray, loglik: np.ndarray, excluded: np.ndarray) -> np.ndarray:
    """``belief (B, G) * exp(loglik (B, G))``, zero where ``excluded``, normalised per row (uniform over the
    rest where every goal left would have probability 0)."""
    with np.errstate(divide="ignore"):
        logit = np.where(excluded | (belief <= 0), -np.inf, np.log(np.maximum(belief, 1e-300)) + loglik)
    if not logit.shape[1]:
        return belief
    top = logit.max(axis=1, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    p = np.exp(logit - top)
    total = p.sum(axis=1, keepdims=True)
    fallback = np.where(excluded.all(axis=1, keepdims=True), 1.0, ~excluded) * 1.0
    fallback = fallback / fallback.sum(axis=1, keepdims=True)
    return np.where(total > 0, p / np.where(total > 0, total, 1.0), fallback)
