"""Gymnasium environments: ``lad/Wheelchair-v0`` (one wheelchair) and its vector form on the batched kernels.

Observation (a ``Dict``):

- ``scan`` ``(720,)`` float32 [m]: the merged 360° scan, channel 0 straight ahead, counter-clockwise; readings
  with no return (+inf) or invalid (nan) are reported as the scan's nominal maximum range, so the observation
  stays inside its Box;
- ``velocity`` ``(2,)`` float32 [m/s, rad/s]: measured linear and angular velocity;
- ``goal`` ``(3,)`` float32 [m, m, rad]: the goal pose in base_link (only when ``goal_conditioned``).

Action: the normalised joystick ``(2,)`` in [-1, 1] (linear, angular). An episode starts at a random goal of
the course and drives to another; it terminates on reaching the goal (within ``goal_tolerance``) and is
truncated after ``EnvConfig.max_episode_steps`` ticks (1200, 120 s, registered as the spec's
``max_episode_steps``, so ``gymnasium.make`` adds a ``TimeLimit`` at the same step; a ``max_episode_steps`` given
to ``make`` can only shorten episodes). The reward is the progress towards the goal [m] minus a time cost per
tick and a cost per contact, plus a bonus on arrival.

Rendering: ``render_mode="rgb_array"`` gives top-down frames (:mod:`lad.sim.render`) of the course, the chair's
footprint and heading, its scan, its goal and, with a ``planner``, the plan from the episode's start to the goal;
``render_fps`` is the tick rate (10 Hz). Gymnasium's ``RecordVideo`` (needs moviepy) and ``HumanRendering`` (needs
pygame; ``gymnasium.make(..., render_mode="human")`` applies it) work on these frames.

Seeds: the vector env takes ``reset(seed=...)`` as Gymnasium's ``SyncVectorEnv`` does (an int ``s`` seeds
wheelchair ``i`` with ``s + i``; a list gives one seed, or ``None``, per wheelchair), and wheelchair ``i`` then
drives the episodes that ``WheelchairEnv.reset(seed=seeds[i])`` would; only the scan and odometry noise of the
batch comes from one stream of its own.

Register by importing this module, or name it in ``gymnasium.make("lad.sim.env:lad/Wheelchair-v0")``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from lad.core.errors import ConfigError, InputError
from lad.core.kinematics import wrap_angle
from lad.sim.render import CourseRenderer
from lad.sim.simulator import SimConfig, SimObservation, SimState, Simulator, observe
from lad.sim.spec import WheelchairSpec
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course
from lad.world.course import Course

ENV_ID = "lad/Wheelchair-v0"
RENDER_MODES = ("rgb_array",)


class PathPlanner(Protocol):
    """What the envs ask of a planner to draw a plan: ``lad.control.planner.Planner`` is one."""

    def plan(self, pose, goal) -> np.ndarray:
        """A path ``(K, 2)`` [m], map frame, from ``pose (3,)`` to ``goal (3,)``."""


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
                 batch_size: int, *, render_mode: str | None = None, planner: PathPlanner | None = None):
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ConfigError(ENV_ID, "render_mode", render_mode, f"None or one of {list(RENDER_MODES)}")
        if planner is not None and not callable(getattr(planner, "plan", None)):
            raise ConfigError(ENV_ID, "planner", planner, "an object with plan(pose, goal) -> (K, 2), e.g. "
                              "lad.control.planner.Planner(course.grid, spec.footprint)")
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
        self.start = np.zeros((batch_size, 3))  # (B, 3) the episode's start pose, map frame
        self.goal = np.zeros((batch_size, 3))  # (B, 3) current goal pose, map frame
        self.distance = np.zeros(batch_size)  # (B,) [m] to the goal at the last tick
        self.steps = np.zeros(batch_size, dtype=np.int64)
        self.clock = np.zeros(batch_size)  # (B,) [s] since each episode's start
        self.render_mode, self.planner = render_mode, planner
        self.renderer = CourseRenderer(course, spec.footprint) if render_mode is not None else None
        self.plans: list[np.ndarray | None] = [None] * batch_size  # (K, 2) each, made when first drawn
        self.last: SimObservation | None = None  # the latest observation (what a frame shows)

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

    def begin(self, rngs: Sequence[np.random.Generator], noise_rng: np.random.Generator,
              options: dict[str, Any] | None) -> SimObservation:
        """Start new episodes for the whole batch: wheelchair ``b``'s start and goal drawn from ``rngs[b]``, the
        simulator reset with ``noise_rng`` as its noise stream."""
        for b in range(self.batch_size):
            self.start[b], self.goal[b] = self.draw_episode(rngs[b], options)
        self.steps[:] = 0
        self.clock[:] = 0.0
        self.plans = [None] * self.batch_size
        self.last = obs = self.sim.reset(self.start.copy(), seed=noise_rng)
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
        dyaw = wrap_angle(self.goal[:, 2] - poses[:, 2])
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
        self.clock += self.sim.config.dt
        return reward, arrived, (self.steps >= cfg.max_episode_steps) & ~arrived

    def info(self, obs: SimObservation, b: int) -> dict[str, Any]:
        """Wheelchair ``b``'s info: its ground-truth ``pose`` (3,), ``contact`` and ``time`` [s] in the episode."""
        return {"pose": obs.poses[b].copy(), "contact": bool(obs.contact[b]), "time": float(self.clock[b])}

    def infos(self, obs: SimObservation) -> dict[str, np.ndarray]:
        """The batch's info as Gymnasium's vector envs lay it out: each key's ``(B, ...)`` values and its
        ``_key`` mask of the wheelchairs that have it (all)."""
        everyone = np.ones(self.batch_size, dtype=bool)
        return {"pose": obs.poses.copy(), "_pose": everyone, "contact": obs.contact.copy(),
                "_contact": everyone.copy(), "time": self.clock.copy(), "_time": everyone.copy()}

    def frame(self, b: int) -> np.ndarray:
        """Wheelchair ``b``'s ``rgb_array`` frame ``(H, W, 3)`` uint8 at the latest observation."""
        if self.last is None:
            raise InputError(ENV_ID, "render", "before reset", "render() after reset()")
        if self.planner is not None and self.plans[b] is None:
            self.plans[b] = np.asarray(self.planner.plan(self.start[b], self.goal[b]), dtype=np.float64)
        obs = self.last
        caption = (f"t {self.clock[b]:.1f} s   step {int(self.steps[b])}   "
                   f"goal {self.distance[b]:.2f} m")
        return self.renderer.frame(obs.poses[b], scan=obs.scan[b], goal=self.goal[b],
                                   goal_radius=self.config.goal_tolerance, plan=self.plans[b],
                                   contact=bool(obs.contact[b]), caption=caption)


class WheelchairEnv(gym.Env):
    """One wheelchair on one course (``lad/Wheelchair-v0``); see the module docstring for spaces and reward.

    Args:
        course: a built-in course name (``lad world list``), a course YAML path, or a Course.
        wheelchair: a built-in spec name (``arta``, ``arty``), a spec YAML path, or a WheelchairSpec.
        config: task and reward settings.
        sim_config: simulator tick and noise settings.
        render_mode: ``None`` or ``"rgb_array"`` (frames ``(H, W, 3)`` uint8 from :meth:`render`).
        planner: draws the plan from each episode's start to its goal in the frames, e.g.
            ``lad.control.planner.Planner(course.grid, spec.footprint)``; ``None`` draws no plan.

    Example:
        >>> import gymnasium as gym
        >>> env = gym.make("lad.sim.env:lad/Wheelchair-v0", course="test", wheelchair="arta", render_mode="rgb_array")
        >>> obs, info = env.reset(seed=0)
        >>> sorted(obs), obs["scan"].shape, env.render().shape
        (['goal', 'scan', 'velocity'], (720,), (672, 640, 3))
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 10}

    def __init__(self, course: str | Course = "test", wheelchair: str | WheelchairSpec = "arta", *,
                 config: EnvConfig | None = None, sim_config: SimConfig | None = None,
                 render_mode: str | None = None, planner: PathPlanner | None = None):
        course, spec = _resolve(course, wheelchair)
        self._task = _Task(course, spec, config or EnvConfig(), sim_config, batch_size=1, render_mode=render_mode,
                           planner=planner)
        self.observation_space = self._task.observation_space
        self.action_space = self._task.action_space
        self.render_mode = render_mode
        self.metadata = _metadata(type(self).metadata, self._task.sim.config)

    @property
    def simulator(self) -> Simulator:
        """The underlying simulator (ground truth in ``simulator.state``)."""
        return self._task.sim

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        obs = self._task.begin([self.np_random], self.np_random, options)
        return _first(self._task.encode(obs)), self._task.info(obs, 0)

    def step(self, action):
        task = self._task
        task.last = obs = task.sim.step_joystick(task.joystick(action).reshape(1, 2))
        reward, terminated, truncated = task.reward(obs)
        return (_first(task.encode(obs)), float(reward[0]), bool(terminated[0]), bool(truncated[0]),
                task.info(obs, 0))

    def render(self) -> np.ndarray | None:
        """The frame ``(H, W, 3)`` uint8 of the latest step (``rgb_array``); ``None`` without a render mode."""
        if self.render_mode is None:
            gym.logger.warn(f"{ENV_ID}: render() without a render mode; make the env with render_mode='rgb_array'")
            return None
        return self._task.frame(0)


class WheelchairVectorEnv(VectorEnv):
    """``num_envs`` wheelchairs on one course, stepped together by the batched simulator kernels.

    Autoreset follows Gymnasium's next-step mode: the step after an episode ends resets that wheelchair
    (its action is ignored, its reward is 0, its observation and info are those of the new episode's start).
    Seeds, infos and episodes are those of ``gymnasium.vector.SyncVectorEnv`` over :class:`WheelchairEnv`
    (see the module docstring); with ``render_mode="rgb_array"``, :meth:`render` gives one frame per wheelchair.

    Args:
        num_envs: B, the wheelchairs driven side by side.
        course, wheelchair, config, sim_config, render_mode, planner: as :class:`WheelchairEnv`.
        max_episode_steps: what ``gymnasium.make_vec`` passes from the spec: episodes are truncated at this
            step; it may not exceed ``config.max_episode_steps`` (set that to drive longer).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 10, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 8, course: str | Course = "test", wheelchair: str | WheelchairSpec = "arta",
                 *, config: EnvConfig | None = None, sim_config: SimConfig | None = None,
                 render_mode: str | None = None, planner: PathPlanner | None = None,
                 max_episode_steps: int | None = None):
        if isinstance(num_envs, bool) or int(num_envs) != num_envs or num_envs < 1:
            raise ConfigError("WheelchairVectorEnv", "num_envs", num_envs, "a positive integer")
        config = config or EnvConfig()
        if max_episode_steps is not None:
            if isinstance(max_episode_steps, bool) or int(max_episode_steps) != max_episode_steps \
                    or not 1 <= max_episode_steps <= config.max_episode_steps:
                raise ConfigError("WheelchairVectorEnv", "max_episode_steps", max_episode_steps,
                                  f"an integer in [1, {config.max_episode_steps}] (config.max_episode_steps; "
                                  "raise that with EnvConfig(max_episode_steps=...) to drive longer)")
            config = replace(config, max_episode_steps=int(max_episode_steps))
        course, spec = _resolve(course, wheelchair)
        self.num_envs = int(num_envs)
        self._task = _Task(course, spec, config, sim_config, batch_size=self.num_envs, render_mode=render_mode,
                           planner=planner)
        self.single_observation_space = self._task.observation_space
        self.single_action_space = self._task.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = render_mode
        self.metadata = _metadata(type(self).metadata, self._task.sim.config)
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._episode_rngs: list[np.random.Generator | None] = [None] * self.num_envs

    @property
    def simulator(self) -> Simulator:
        """The underlying batched simulator."""
        return self._task.sim

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        """New episodes for every wheelchair; ``seed`` as ``SyncVectorEnv.reset`` takes it.

        Args:
            seed: ``None`` (each wheelchair's episode stream goes on), an int ``s`` (wheelchair ``i`` is seeded
                with ``s + i``) or one int or ``None`` per wheelchair.
            options: ``start``/``goal`` goal ids, for every wheelchair (as :meth:`WheelchairEnv.reset`).
        """
        seeds = self._seeds(seed)
        for b, s in enumerate(seeds):
            if s is not None or self._episode_rngs[b] is None:
                self._episode_rngs[b] = seeding.np_random(s)[0]
        if isinstance(seed, (int, np.integer)):
            super().reset(seed=int(seed))  # the noise stream, seeded as VectorEnv seeds it
        elif any(s is not None for s in seeds):
            entropy = [s for s in seeds if s is not None]
            self._np_random, self._np_random_seed = np.random.default_rng(entropy), -1
        obs = self._task.begin(self._episode_rngs, self.np_random, options)
        self._needs_reset[:] = False
        return self._task.encode(obs), self._task.infos(obs)

    def _seeds(self, seed) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            return [None] * n
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            return [int(seed) + i for i in range(n)]
        if isinstance(seed, (str, bytes)) or not isinstance(seed, Sequence) or len(seed) != n or not all(
                s is None or (isinstance(s, (int, np.integer)) and not isinstance(s, bool) and s >= 0) for s in seed):
            raise InputError("WheelchairVectorEnv.reset", "seed", seed,
                             f"None, an int, or a list of {n} non-negative ints or None (one per wheelchair)")
        return [None if s is None else int(s) for s in seed]

    def step(self, actions):
        task = self._task
        actions = task.joystick(actions).reshape(self.num_envs, 2)
        resetting = self._needs_reset.copy()
        if resetting.any():
            actions[resetting] = 0.0
        task.last = obs = task.sim.step_joystick(actions)
        if resetting.any():
            task.last = obs = self._restart(obs, resetting)
        reward, terminated, truncated = task.reward(obs)
        reward[resetting], terminated[resetting], truncated[resetting] = 0.0, False, False
        task.steps[resetting] = 0
        task.clock[resetting] = 0.0
        self._needs_reset = terminated | truncated
        return task.encode(obs), reward, terminated, truncated, task.infos(obs)

    def _restart(self, obs: SimObservation, rows: np.ndarray) -> SimObservation:
        """``obs`` with the wheelchairs of ``rows (B,)`` bool placed at rest at the starts of new episodes and
        sensed there: their tick is the reset (as ``WheelchairEnv.reset`` senses it), not a move."""
        task, sim = self._task, self._task.sim
        for b in np.flatnonzero(rows):
            task.start[b], task.goal[b] = task.draw_episode(self._episode_rngs[b], None)
            task.plans[b] = None
            sim.teleport(int(b), task.start[b])
        state = sim.state
        at_rest = SimState(state.time, state.poses[rows], state.velocities[rows],
                           np.zeros(np.count_nonzero(rows), dtype=bool))
        fresh = observe(at_rest, segments=sim.segments, rig=sim.rig, config=sim.config,
                        rng=self.np_random)  # (the noise stream sim.reset got)
        merged = {"scan": obs.scan.copy(), "odometry": obs.odometry.copy(), "contact": obs.contact.copy()}
        for name, values in merged.items():
            values[rows] = getattr(fresh, name)
        task.distance[rows] = task.distance_to_goal(state.poses)[rows]
        return SimObservation(time=obs.time, poses=state.poses, **merged)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One frame ``(H, W, 3)`` uint8 per wheelchair (``rgb_array``), as ``SyncVectorEnv.render`` gives them."""
        if self.render_mode is None:
            gym.logger.warn(f"{ENV_ID}: render() without a render mode; make the env with render_mode='rgb_array'")
            return None
        return tuple(self._task.frame(b) for b in range(self.num_envs))


def _metadata(metadata: dict[str, Any], sim_config: SimConfig) -> dict[str, Any]:
    """The class's metadata with ``render_fps`` at the simulator's tick rate (10 Hz unless ``dt`` says else)."""
    return {**metadata, "render_fps": 1.0 / sim_config.dt}


def _first(batch: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {k: v[0] for k, v in batch.items()}


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="lad.sim.env:WheelchairEnv",
                 vector_entry_point="lad.sim.env:WheelchairVectorEnv",
                 max_episode_steps=EnvConfig().max_episode_steps)
