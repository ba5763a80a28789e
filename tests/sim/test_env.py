"""The Gymnasium environments: API conformance, determinism and vector autoreset."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from lad.sim.env import ENV_ID, EnvConfig, WheelchairEnv, WheelchairVectorEnv


@pytest.fixture(scope="module")
def env():
    return WheelchairEnv(course="test", wheelchair="arta")


def test_passes_gymnasium_check_env(env):
    check_env(env, skip_render_check=True)


def test_registered_and_makeable():
    made = gym.make(ENV_ID, course="test", wheelchair="arty")
    obs, _ = made.reset(seed=1)
    assert made.observation_space.contains(obs)
    made.close()


def rollout(env, seed: int, n: int = 80):
    obs, _ = env.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-1, 1, size=(n, 2)).astype(np.float32)
    out = [obs["scan"].copy()]
    rewards = []
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append(obs["scan"].copy())
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(out), np.array(rewards), info["pose"]


def test_reset_with_seed_twice_gives_identical_rollouts(env):
    a = rollout(env, seed=5)
    b = rollout(env, seed=5)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    c = rollout(env, seed=6)
    assert not np.array_equal(a[2], c[2])


def test_observation_holds_goal_in_base_link(env):
    obs, info = env.reset(seed=0, options={"start": 1, "goal": 2})
    course = env.simulator  # the goal vector is the goal seen from the chair
    goal = env._task.goal[0]
    pose = info["pose"]
    d = goal[:2] - pose[:2]
    assert np.hypot(*obs["goal"][:2]) == pytest.approx(np.hypot(*d), rel=1e-5)
    assert course.state.poses.shape == (1, 3)


def test_moving_towards_the_goal_is_rewarded(env):
    env.reset(seed=0, options={"start": 1, "goal": 2})
    task = env._task
    before = task.distance[0]
    obs, reward, *_ = env.step(np.zeros(2, dtype=np.float32))
    assert reward == pytest.approx(-EnvConfig().time, abs=1e-9)
    assert task.distance[0] == pytest.approx(before)


def test_vector_env_batches_and_autoresets_next_step():
    venv = WheelchairVectorEnv(num_envs=4, course="test", wheelchair="arta",
                               config=EnvConfig(max_episode_steps=3))
    obs, _ = venv.reset(seed=0)
    assert obs["scan"].shape == (4, 720) and venv.observation_space.contains(obs)
    actions = np.zeros((4, 2), dtype=np.float32)
    for _ in range(3):
        obs, reward, terminated, truncated, _ = venv.step(actions)
    assert truncated.all() and not terminated.any()
    obs, reward, terminated, truncated, _ = venv.step(actions + 1.0)  # ignored: this step resets
    np.testing.assert_array_equal(reward, 0.0)
    assert not (terminated | truncated).any()
    np.testing.assert_array_equal(venv.simulator.state.velocities, 0.0)


def test_make_vec_uses_the_batched_entry_point():
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", course="test")
    assert isinstance(venv.unwrapped, WheelchairVectorEnv)
    obs, _ = venv.reset(seed=2)
    assert obs["velocity"].shape == (3, 2)
