"""Gymnasium environments: ``lad/Wheelchair-v0`` (one wheelchair) and its vector form on the batched kernels.

Observation (a ``Dict``):

- ``scan`` ``(720,)`` float32 [m]: the merged 360° scan, channel 0 straight ahead, counter-clockwise; readings
  with no return (+inf) or invalid (nan) are reported as the scan's nominal maximum range, so the observation
  stays inside its Box;
- ``velocity`` ``(2,)`` float32 [m/s, rad/s]: measured linear and angular velocity;
- ``goal`` ``(3,)`` float32 [m, m, rad]: the goal pose in base_link (only when ``goal_conditioned``).

Action: the normalised joystick ``(2,)`` in [-1, 1] (linear, angular). An episode starts at a random goal of
the course and drives to another; it terminates on reaching the goal (within ``goal_tolerance``) and is
truncated after ``max_episode_steps`` ticks. The reward is the progress towards the goal [m] minus a time cost
per tick and a cost per contact, plus a bonus on arrival.

Register by importing this module, or name it in ``gymnasium.make("lad.sim.env:lad/Wheelchair-v0")``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from lad.core.errors import ConfigError, InputError
from lad.sim.simulator import SimConfig, SimObservation, Simulator
from lad.sim.spec import WheelchairSpec
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course
from lad.world.course import Course

ENV_ID = "lad/Wheelchair-v0"


@dataclass(frozen=True, kw_only=True)
class EnvConfig:
    """Task and reward of the wheelchair environment; each reward term is scaled by the key of its name."""

    max_episode_steps: int = 1200  # ticks (120 s at 10 Hz)
    goal_conditioned: bool = True  # include the goal in the observation
    goal_tolerance: float = 0.3  # [m] arrival radius
    progress: float = 1.0  # reward per metre of progress towards the goal
    time: float = 0.01  # cost per tick
    contact: float = 1.0  # cost per tick in contact with an obstacle
    arrival: float = 10.0  # bonus on reaching the goal

    def __post_init__(self) -> None:
        if int(self.max_episode_steps) != self.max_episode_steps or self.max_episode_steps < 1:
            raise ConfigError("EnvConfig", "max_episode_steps", self.max_episode_steps, "a positive integer")
        if not self.goal_tolerance > 0:
            raise ConfigError("EnvConfig", "goal_tolerance", self.goal_tolerance, "a positive distance [m]")


def _resolve(course: str | Course, wheelchair: str | WheelchairSpec) -> tuple[Course, WheelchairSpec]:
    course = get_course(course) if isinstance(course, str) else course
    spec = get_spec(wheelchair) if isinstance(wheelchair, str) else wheelchair
    return course, spec


class _Task:
    """Goal bookkeeping and observation encoding shared by the single and the vector environment."""

    def __init__(self, course: Course, spec: WheelchairSpec, config: EnvConfig, sim_config: SimConfig | None,
                 batch_size: int):
        if len(course.goals) < 2:
            raise InputError(course.name, "goals", len(course.goals), "a course with at least 2 goals")
        self.course, self.spec, self.config = course, spec, config
        self.sim = Simulator(course.segments, spec, config=sim_config)
        self.goal_ids = np.array(sorted(course.goals), dtype=np.int64)
        self.goal_poses = np.array([course.goals[g].as_array() for g in self.goal_ids])  # (G, 3)
        self.range_max = self.sim.range_max
        n = self.sim.rig.n_channels
        max_v = max(spec.max_linear_speed, spec.max_reverse_speed)
        fields: dict[str, spaces.Space] = {
            "scan": spaces.Box(0.0, self.range_max, (n,), np.float32),
            "velocity": spaces.Box(np.array([-max_v, -spec.max_angular_speed], np.float32) * 2,
                                   np.array([max_v, spec.max_angular_speed], np.float32) * 2, (2,), np.float32),
        }
        if config.goal_conditioned:
            reach = float(np.hypot(*course.grid.size_m)) + 1.0  # [m] no goal is farther than the map's diagonal
            fields["goal"] = spaces.Box(np.array([-reach, -reach, -np.pi], np.float32),
                                        np.array([reach, reach, np.pi], np.float32), (3,), np.float32)
        self.observation_space = spaces.Dict(fields)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.batch_size = batch_size
        self.goal = np.zeros((batch_size, 3))  # (B, 3) current goal pose, map frame
        self.distance = np.zeros(batch_size)  # (B,) [m] to the goal at the last tick
        self.steps = np.zeros(batch_size, dtype=np.int64)

    def draw_episode(self, rng: np.random.Generator, options: dict[str, Any] | None) -> tuple[np.ndarray, np.ndarray]:
        """Start and goal poses ``(3,)`` for a new episode; ``options`` may name ``start``/``goal`` goal ids."""
        options = options or {}
        ids = list(self.goal_ids)
        start_id = options.get("start", ids[int(rng.integers(len(ids)))])
        others = [g for g in ids if g != start_id]
        goal_id = options.get("goal", others[int(rng.integers(len(others)))])
        for key, gid in (("start", start_id), ("goal", goal_id)):
            if gid not in self.course.goals:
                raise InputError(f"{ENV_ID} reset options", key, gid, f"one of the goal ids {ids}")
        return self.course.goals[start_id].as_array(), self.course.goals[goal_id].as_array()

    def begin(self, rng: np.random.Generator, options: dict[str, Any] | None) -> SimObservation:
        """Start new episodes for the whole batch: draw starts and goals, reset the simulator."""
        starts = np.empty((self.batch_size, 3))
        for b in range(self.batch_size):
            starts[b], self.goal[b] = self.draw_episode(rng, options)
        self.steps[:] = 0
        obs = self.sim.reset(starts, seed=rng)
        self.distance = self.distance_to_goal(obs.poses)
        return obs

    def distance_to_goal(self, poses: np.ndarray) -> np.ndarray:
        """[m] from each wheelchair ``(B, 3)`` to its goal, ``(B,)``."""
        return np.hypot(*(self.goal[:, :2] - poses[:, :2]).T)

    @staticmethod
    def joystick(action) -> np.ndarray:
        """Actions as finite joystick commands in [-1, 1] (NaN reads as 0, the stick at rest)."""
        return np.clip(np.nan_to_num(np.asarray(action, dtype=np.float64), nan=0.0), -1.0, 1.0)

    def goal_in_base(self, poses: np.ndarray) -> np.ndarray:
        """The current goals in each wheelchair's base_link, ``(B, 3)``."""
        d = self.goal[:, :2] - poses[:, :2]
        c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
        dyaw = (self.goal[:, 2] - poses[:, 2] + np.pi) % (2 * np.pi) - np.pi
        return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], dyaw], axis=1)

    def encode(self, obs: SimObservation, rows: slice | np.ndarray = slice(None)) -> dict[str, np.ndarray]:
        """Batched observation dict for the wheelchairs in ``rows``."""
        scan = np.where(np.isfinite(obs.scan[rows]), obs.scan[rows], self.range_max)
        out = {"scan": np.clip(scan, 0.0, self.range_max).astype(np.float32),
               "velocity": obs.odometry[rows].astype(np.float32)}
        if self.config.goal_conditioned:
            out["goal"] = self.goal_in_base(obs.poses)[rows].astype(np.float32)
        return out

    def reward(self, obs: SimObservation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(reward, terminated, truncated)`` for every wheelchair, updating the progress bookkeeping."""
        cfg = self.config
        distance = self.distance_to_goal(obs.poses)
        arrived = distance <= cfg.goal_tolerance
        reward = (cfg.progress * (self.distance - distance) - cfg.time - cfg.contact * obs.contact
                  + cfg.arrival * arrived)
        self.distance = distance
        self.steps += 1
        return reward, arrived, (self.steps >= cfg.max_episode_steps) & ~arrived

    @staticmethod
    def info(obs: SimObservation, b: int) -> dict[str, Any]:
        return {"pose": obs.poses[b].copy(), "contact": bool(obs.contact[b]), "time": obs.time}


class WheelchairEnv(gym.Env):
    """One wheelchair on one course (``lad/Wheelchair-v0``); see the module docstring for spaces and reward.

    Args:
        course: a built-in course name (``lad world list``), a course YAML path, or a Course.
        wheelchair: a built-in spec name (``arta``, ``arty``), a spec YAML path, or a WheelchairSpec.
        config: task and reward settings.
        sim_config: simulator tick and noise settings.

    Example:
        >>> import gymnasium as gym
        >>> env = gym.make("lad.sim.env:lad/Wheelchair-v0", course="test", wheelchair="arta")
        >>> obs, info = env.reset(seed=0)
        >>> sorted(obs), obs["scan"].shape
        (['goal', 'scan', 'velocity'], (720,))
    """

    metadata = {"render_modes": []}

    def __init__(self, course: str | Course = "test", wheelchair: str | WheelchairSpec = "arta", *,
                 config: EnvConfig | None = None, sim_config: SimConfig | None = None):
        course, spec = _resolve(course, wheelchair)
        self._task = _Task(course, spec, config or EnvConfig(), sim_config, batch_size=1)
        self.observation_space = self._task.observation_space
        self.action_space = self._task.action_space

    @property
    def simulator(self) -> Simulator:
        """The underlying simulator (ground truth in ``simulator.state``)."""
        return self._task.sim

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs = self._task.begin(self.np_random, options)
        return _first(self._task.encode(obs)), self._task.info(obs, 0)

    def step(self, action):
        task = self._task
        obs = task.sim.step_joystick(task.joystick(action).reshape(1, 2))
        reward, terminated, truncated = task.reward(obs)
        return (_first(task.encode(obs)), float(reward[0]), bool(terminated[0]), bool(truncated[0]),
                task.info(obs, 0))


class WheelchairVectorEnv(VectorEnv):
    """``num_envs`` wheelchairs on one course, stepped together by the batched simulator kernels.

    Autoreset follows Gymnasium's next-step mode: the step after an episode ends resets that wheelchair
    (its action is ignored, its reward is 0).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, course: str | Course = "test", wheelchair: str | WheelchairSpec = "arta",
                 *, config: EnvConfig | None = None, sim_config: SimConfig | None = None, **_: Any):
        if int(num_envs) != num_envs or num_envs < 1:
            raise ConfigError("WheelchairVectorEnv", "num_envs", num_envs, "a positive integer")
        course, spec = _resolve(course, wheelchair)
        self.num_envs = int(num_envs)
        self._task = _Task(course, spec, config or EnvConfig(), sim_config, batch_size=self.num_envs)
        self.single_observation_space = self._task.observation_space
        self.single_action_space = self._task.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)

    @property
    def simulator(self) -> Simulator:
        """The underlying batched simulator."""
        return self._task.sim

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs = self._task.begin(self.np_random, options)
        self._needs_reset[:] = False
        return self._task.encode(obs), {}

    def step(self, actions):
        task = self._task
        actions = task.joystick(actions).reshape(self.num_envs, 2)
        resetting = self._needs_reset.copy()
        if resetting.any():
            poses = task.sim.state.poses.copy()
            for b in np.flatnonzero(resetting):
                poses[b], task.goal[b] = task.draw_episode(self.np_random, None)
                task.sim.teleport(int(b), poses[b])
                task.steps[b] = 0
            actions[resetting] = 0.0
        obs = task.sim.step_joystick(actions)
        if resetting.any():
            # A reset wheelchair starts from rest at its new start: its tick is the reset, not a move.
            task.distance[resetting] = task.distance_to_goal(obs.poses)[resetting]
        reward, terminated, truncated = task.reward(obs)
        reward[resetting], terminated[resetting], truncated[resetting] = 0.0, False, False
        task.steps[resetting] = 0
        self._needs_reset = terminated | truncated
        return task.encode(obs), reward, terminated, truncated, {}


def _first(batch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: v[0] for k, v in batch.items()}


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="lad.sim.env:WheelchairEnv",
                 vector_entry_point="lad.sim.env:WheelchairVectorEnv")
