"""A simulated participant: Bayesian goal inference from the cues an interface combination shows.

The participant keeps a belief over the numbered goals (uniform at the start) and, at every tick, weighs the
evidence of each cue it is shown:

- **map** (always): the wheelchair's motion on the map. A driver who is (noisily) rational about reaching goal
  ``g`` makes progress along ``g``'s cost-to-go field ``V_g`` (metres of travel around the obstacles, the
  planner's wavefront field). With a Boltzmann-rational driver (Dragan & Srinivasa's goal inference),
  ``log P(x_0..x_t | g) = beta_map * (V_g(x_0) - V_g(x_t)) + const``; the position used is where the odometry
  (speed and turn rate) carries the chair in ``motion_horizon`` seconds, so that the heading counts too.
- **haptic**: the driver's stick, as the assistant's paired stick feels it (averaged over ``stick_window``
  seconds: the tremor's shaking is felt, the push under it is the cue). Where the stick would carry the chair
  in ``stick_horizon`` seconds, compared with where it is now: ``beta_haptic * (V_g(x_t) - V_g(x_stick))``.
  It is the intention ahead of the motion (the stick moves before the inert chair does).
- **gaze**: the seated human's head. The evidence is a von Mises likelihood of the head's yaw in the map frame
  around the bearing of each goal, averaged over the last ``gaze_memory`` seconds (glances at obstacles and at
  the path come and go): ``kappa_gaze * mean cos(gaze_map - bearing_g)``. The bearing is either the straight
  line to the goal (``gaze_reference="goal"``) or the direction of the point ``gaze_lookahead`` metres along
  the way to the goal (``"path"``, the descent of ``V_g``).

The posterior is the softmax of the summed log-likelihoods. The participant takes over as soon as the most
probable goal's posterior reaches ``threshold`` (not before ``min_time``), after a ``reaction_time``; a
participant never that sure takes over at the end of the drive with its best guess.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lad.agents.goal_inference import CandidateFields, predict_positions
from lad.core.errors import ConfigError
from lad.evaluate.study.stimuli import Drive
from lad.world.course import Course


@dataclass(frozen=True, kw_only=True)
class ParticipantConfig:
    """How the simulated participant weighs the cues and when it takes over."""

    beta_map: float = 1.0  # [1/m] rationality of the driver along the cost-to-go
    motion_horizon: float = 1.0  # [s] look-ahead of the odometry's motion
    beta_haptic: float = 1.0  # [1/m] weight of the stick's implied progress
    stick_window: float = 1.0  # [s] the stick is averaged over this window
    stick_horizon: float = 1.5  # [s] where the averaged stick carries the chair
    kappa_gaze: float = 2.0  # [-] concentration of the gaze likelihood
    gaze_memory: float = 3.0  # [s] time constant of the gaze average
    gaze_reference: str = "goal"  # "goal" (straight bearing) or "path" (along V_g)
    gaze_lookahead: float = 1.5  # [m] along the way to the goal, for gaze_reference="path"
    threshold: float = 0.8  # posterior of the best goal that triggers the take-over
    min_time: float = 1.0  # [s] no take-over before this
    reaction_time: float = 0.4  # [s] from the decision to the button press

    def __post_init__(self) -> None:
        for name in ("beta_map", "motion_horizon", "beta_haptic", "stick_window", "stick_horizon", "kappa_gaze",
                     "gaze_memory", "gaze_lookahead", "min_time", "reaction_time"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError("ParticipantConfig", name, value, "a finite number >= 0")
        if not 0 < self.threshold <= 1:
            raise ConfigError("ParticipantConfig", "threshold", self.threshold, "a probability in (0, 1]")
        if self.gaze_reference not in ("goal", "path"):
            raise ConfigError("ParticipantConfig", "gaze_reference", self.gaze_reference, "'goal' or 'path'")


class GoalFields(CandidateFields):
    """Cost-to-go fields ``V_g`` [m] of the candidate goals of one course, defined everywhere on the grid: the
    remote assistant's :class:`lad.agents.goal_inference.CandidateFields`, with the goals as the study's tuple
    ``goals`` and their positions ``goal_xy (G, 2)`` [m], and the gaze cue's walk down the fields (:meth:`along`).

    Args:
        course: the course.
        goals: the candidate goal ids.
        footprint: ``(M, 2)`` [m] the wheelchair's outline (the planner's inflation).
    """

    def __init__(self, course: Course, goals: Sequence[int], footprint: np.ndarray):
        super().__init__(course, goals, footprint)
        self.goals = tuple(int(g) for g in self.goal_ids)
        self.goal_xy = self.goal_poses[:, :2]  # (G, 2) [m]

    def along(self, xy: np.ndarray, distance: float, step: float = 0.1) -> np.ndarray:
        """The points ``distance`` metres down each goal's field from ``xy (N, 2)``: ``(N, G, 2)`` [m]."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        n, g = len(xy), len(self.goals)
        points = np.repeat(xy[:, None, :], g, axis=1)  # (N, G, 2)
        h = self.grid.resolution
        for _ in range(int(round(distance / step))):
            flat = points.reshape(-1, 2)
            dx = (self._at_goalwise(flat + [h, 0.0]) - self._at_goalwise(flat - [h, 0.0])) / (2 * h)
            dy = (self._at_goalwise(flat + [0.0, h]) - self._at_goalwise(flat - [0.0, h])) / (2 * h)
            grad = np.stack([dx, dy], axis=-1).reshape(n, g, 2)
            norm = np.linalg.norm(grad, axis=-1, keepdims=True)
            move = np.where(norm > 1e-9, -grad / np.maximum(norm, 1e-9), 0.0)
            # Never step past the goal itself.
            to_goal = self.goal_xy[None] - points
            left = np.linalg.norm(to_goal, axis=-1, keepdims=True)
            points = points + move * np.minimum(step, left)
        return points

    def _at_goalwise(self, flat: np.ndarray) -> np.ndarray:
        """``V_g`` of goal ``g`` at ``flat[i]`` where ``i % G == g``: ``(N * G,)``."""
        g = len(self.goals)
        values = self.at(flat)  # (N*G, G)
        return values[np.arange(len(flat)), np.arange(len(flat)) % g]


def _trailing_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Mean of the last ``window`` rows up to each row ``(T, ...)`` (shorter at the start)."""
    if window <= 1:
        return values
    c = np.cumsum(np.concatenate([np.zeros((1, *values.shape[1:])), values]), axis=0)
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(idx - window, 0)
    return (c[idx] - c[lo]) / (idx - lo).reshape(-1, *([1] * (values.ndim - 1)))


def _leaky_mean(values: np.ndarray, dt: float, tau: float) -> np.ndarray:
    """Exponentially weighted mean ``(T, G)`` with time constant ``tau`` [s], normalised by the weight so far."""
    a = math.exp(-dt / tau) if tau > 0 else 0.0
    out = np.empty_like(values)
    acc = np.zeros(values.shape[1:])
    weight = 0.0
    for t in range(len(values)):
        acc = a * acc + values[t]
        weight = a * weight + 1.0
        out[t] = acc / weight
    return out


@dataclass(frozen=True)
class Inference:
    """The participant's belief over one drive: ``posterior (T, G)`` over ``goals``, and its decision."""

    goals: tuple[int, ...]
    time: np.ndarray  # (T,) [s]
    posterior: np.ndarray  # (T, G)
    picked: int
    takeover_time: float  # [s]


def cue_loglik(drive: Drive, cues: frozenset[str], fields: GoalFields, config: ParticipantConfig,
               joystick_to_twist) -> np.ndarray:
    """The summed log-likelihoods ``(T, G)`` of the shown cues at every tick of ``drive``.

    Args:
        drive: the drive.
        cues: a subset of ``{"haptic", "gaze"}`` (the map is always shown).
        fields: the candidate goals' cost-to-go fields.
        config: the participant.
        joystick_to_twist: the wheelchair's stick mapping (``WheelchairSpec.joystick_to_twist``).
    """
    pose, dt = drive.pose, drive.dt
    ahead = predict_positions(pose, drive.velocity, config.motion_horizon)
    v0 = fields.at(pose[:1, :2])  # (1, G)
    loglik = config.beta_map * (v0 - fields.at(ahead))  # (T, G)
    if "haptic" in cues:
        stick = _trailing_mean(drive.stick, max(1, int(round(config.stick_window / dt))))
        reach = predict_positions(pose, joystick_to_twist(stick), config.stick_horizon)
        loglik = loglik + config.beta_haptic * (fields.at(pose[:, :2]) - fields.at(reach))
    if "gaze" in cues:
        if config.gaze_reference == "goal":
            delta = fields.goal_xy[None] - pose[:, None, :2]  # (T, G, 2)
        else:
            delta = fields.along(pose[:, :2], config.gaze_lookahead) - pose[:, None, :2]
        bearing = np.arctan2(delta[..., 1], delta[..., 0])  # (T, G)
        looking = pose[:, 2] + drive.gaze  # (T,) [rad] map frame
        loglik = loglik + config.kappa_gaze * _leaky_mean(np.cos(looking[:, None] - bearing), dt,
                                                          config.gaze_memory)
    return loglik


def belief(drive: Drive, cues: frozenset[str], fields: GoalFields, config: ParticipantConfig,
           joystick_to_twist) -> np.ndarray:
    """The posterior ``(T, G)`` over the candidate goals at every tick (uniform prior, softmax of the cues)."""
    loglik = cue_loglik(drive, cues, fields, config, joystick_to_twist)
    loglik = loglik - loglik.max(axis=1, keepdims=True)
    posterior = np.exp(loglik)
    return posterior / posterior.sum(axis=1, keepdims=True)


def decide(drive: Drive, posterior: np.ndarray, goals: Sequence[int], config: ParticipantConfig
           ) -> tuple[int, float]:
    """The take-over rule on a posterior ``(T, G)``: the goal picked and the take-over time [s]."""
    sure = (posterior.max(axis=1) >= config.threshold) & (drive.time >= config.min_time)
    if sure.any():
        t = int(np.argmax(sure))
        takeover = min(float(drive.time[t]) + config.reaction_time, drive.duration)
    else:
        t = len(drive.time) - 1
        takeover = drive.duration
    return int(goals[int(np.argmax(posterior[t]))]), takeover


def infer_goal(drive: Drive, cues: frozenset[str], fields: GoalFields, config: ParticipantConfig,
               joystick_to_twist) -> Inference:
    """The participant's belief over ``drive`` under the shown ``cues``, and when it takes over with which goal."""
    posterior = belief(drive, cues, fields, config, joystick_to_twist)
    picked, takeover = decide(drive, posterior, fields.goals, config)
    return Inference(fields.goals, drive.time, posterior, picked, takeover)
