"""The Gymnasium environments: API conformance, determinism and vector autoreset."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

from lad.core.errors import ConfigError, InputError
from lad.sim.env import ENV_ID, EnvConfig, WheelchairEnv, WheelchairVectorEnv
from lad.sim.simulator import SimConfig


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


# -- episode length and seeds ---------------------------------------------------------------------------------

def test_the_spec_registers_the_step_limit_the_env_truncates_at():
    assert gym.spec(ENV_ID).max_episode_steps == EnvConfig().max_episode_steps
    made = gym.make(ENV_ID, course="test")
    made.reset(seed=0, options={"start": 1, "goal": 2})
    still = np.zeros(2, dtype=np.float32)  # standing still never arrives
    ends = [made.step(still)[3] for _ in range(EnvConfig().max_episode_steps)]
    assert ends[-1] and not any(ends[:-1])
    made.close()


def test_make_vec_truncates_at_the_spec_limit_or_a_shorter_one():
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    assert venv.unwrapped._task.config.max_episode_steps == gym.spec(ENV_ID).max_episode_steps
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=3)
    venv.reset(seed=0)
    truncated = [venv.step(np.zeros((2, 2), dtype=np.float32))[3] for _ in range(3)]
    assert truncated[-1].all() and not np.any(truncated[:-1])
    with pytest.raises(ConfigError, match="max_episode_steps"):
        gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=5000)


NOISELESS = SimConfig(scan_noise=False)  # (the batch's noise is one stream; without it, episodes are comparable)


def _sync_and_batched(n: int, steps: int = 4, **kwargs):
    make = lambda: WheelchairEnv(course="test", config=EnvConfig(max_episode_steps=steps),  # noqa: E731
                                 sim_config=NOISELESS, **kwargs)
    sync = gym.vector.SyncVectorEnv([make for _ in range(n)])
    batched = WheelchairVectorEnv(n, course="test", config=EnvConfig(max_episode_steps=steps),
                                  sim_config=NOISELESS, **kwargs)
    return sync, batched


@pytest.mark.parametrize("seed", [[1, 2, 3], 7, [5, None, 9]])
def test_vector_env_takes_seeds_and_drives_the_episodes_of_gymnasiums_sync_vector_env(seed):
    sync, batched = _sync_and_batched(3)
    expected, got = sync.reset(seed=seed), batched.reset(seed=seed)
    if isinstance(seed, list) and None in seed:  # an unseeded wheelchair's episode is its own draw
        seeded = [i for i, s in enumerate(seed) if s is not None]
        for key in ("scan", "goal"):
            np.testing.assert_array_equal(got[0][key][seeded], expected[0][key][seeded], err_msg=key)
        return
    assert data_equivalence(got, expected, exact=True)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(14, 3, 2)).astype(np.float32)
    for a in actions:  # episodes of 4 steps: three autoresets each
        expected, got = sync.step(a), batched.step(a)
        assert data_equivalence(got, expected, exact=True)


def test_vector_env_refuses_a_seed_list_of_the_wrong_length_as_sync_vector_env_does():
    sync, batched = _sync_and_batched(3)
    with pytest.raises(ValueError):
        sync.reset(seed=[1, 2])
    with pytest.raises(InputError, match="3 non-negative ints"):
        batched.reset(seed=[1, 2])
    with pytest.raises(InputError, match="seed"):
        batched.reset(seed="12")


def test_vector_env_seed_none_goes_on_with_each_wheelchairs_stream():
    _, batched = _sync_and_batched(2)
    batched.reset(seed=[3, 4])
    first = batched.reset()[0]["goal"]
    again = _sync_and_batched(2)[1]
    again.reset(seed=[3, 4])
    np.testing.assert_array_equal(again.reset()[0]["goal"], first)
