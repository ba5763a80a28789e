"""Gymnasium rendering: rgb_array frames that show the course, the chair, its scan, goal and plan, and that
Gymnasium's own checker and wrappers accept."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.utils.passive_env_checker import env_render_passive_checker

from lad.control.planner import Planner
from lad.core.errors import ConfigError, InputError
from lad.sim import render
from lad.sim.env import ENV_ID, EnvConfig, WheelchairEnv, WheelchairVectorEnv
from lad.sim.render import CourseRenderer
from lad.sim.simulator import SimConfig
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course


@pytest.fixture(scope="module")
def course():
    return get_course("test")


@pytest.fixture(scope="module")
def planner(course):
    return Planner(course.grid, get_spec("arta").footprint)


def _count(frame: np.ndarray, colour) -> int:
    return int(np.all(frame == np.array(colour, dtype=np.uint8), axis=-1).sum())


def test_gym_make_with_rgb_array_renders_and_declares_its_modes_and_fps():
    env = gym.make(ENV_ID, course="test", render_mode="rgb_array")  # with the passive checker
    assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] == pytest.approx(10.0)
    env.reset(seed=0)
    frame = env_render_passive_checker(env.unwrapped)
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    env.step(env.action_space.sample())
    assert env.render().shape == frame.shape
    env.close()


def test_check_env_passes_with_its_render_checks():
    env = gym.make(ENV_ID, course="test", render_mode="rgb_array")
    check_env(env.unwrapped)  # renders in every declared mode through env.spec.make
    env.close()


def test_render_fps_is_the_tick_rate():
    assert WheelchairEnv(sim_config=SimConfig(dt=0.05)).metadata["render_fps"] == pytest.approx(20.0)


def test_a_frame_shows_the_chair_scan_goal_and_plan(planner):
    env = WheelchairEnv(course="test", render_mode="rgb_array", planner=planner)
    obs, info = env.reset(seed=0, options={"start": 1, "goal": 2})
    frame = env.render()
    renderer = env._task.renderer
    chair = np.rint(renderer.to_pixels(info["pose"][:2])[0]).astype(int)  # base_link, inside the footprint
    neighbourhood = frame[chair[1] - 3:chair[1] + 4, chair[0] - 3:chair[0] + 4]
    assert _count(neighbourhood, render.CHAIR) > 0
    assert _count(frame, render.SCAN) > 100  # the walls around, seen by 720 channels
    goal = np.rint(renderer.to_pixels(env._task.goal[0, :2])[0]).astype(int)
    reach = int(EnvConfig().goal_tolerance * renderer.pixels_per_metre) + 3  # [px] the ring and its width
    ring = frame[goal[1] - reach:goal[1] + reach + 1, goal[0] - reach:goal[0] + reach + 1]
    assert _count(ring, render.GOAL) > 10
    plan = env._task.plans[0]
    np.testing.assert_array_equal(plan, planner.plan(env._task.start[0], env._task.goal[0]))
    middle = np.rint(renderer.to_pixels(plan[len(plan) // 2])[0]).astype(int)
    assert _count(frame[middle[1] - 2:middle[1] + 3, middle[0] - 2:middle[0] + 3], render.PLAN) > 0
    plain = WheelchairEnv(course="test", render_mode="rgb_array")
    plain.reset(seed=0, options={"start": 1, "goal": 2})
    assert _count(plain.render(), render.PLAN) == 0


def test_frames_follow_the_chair_and_are_deterministic():
    def frames(seed):
        env = WheelchairEnv(course="test", render_mode="rgb_array")
        env.reset(seed=seed)
        out = [env.render()]
        for _ in range(5):
            env.step(np.array([1.0, 0.3], dtype=np.float32))
            out.append(env.render())
        return out

    first, again = frames(3), frames(3)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first[0], first[-1])


def test_a_chair_in_contact_is_outlined_in_red(course):
    renderer = CourseRenderer(course, get_spec("arta").footprint)
    pose = course.goals[1].as_array()
    free, touching = renderer.frame(pose), renderer.frame(pose, contact=True)
    assert _count(touching, render.CONTACT) > _count(free, render.CONTACT)


def test_rendering_without_a_mode_warns_and_a_wrong_mode_is_refused():
    env = WheelchairEnv(course="test")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    with pytest.raises(ConfigError, match="render_mode"):
        WheelchairEnv(course="test", render_mode="ansi")
    with pytest.raises(InputError, match="reset"):
        WheelchairEnv(course="test", render_mode="rgb_array").render()
    with pytest.raises(ConfigError, match="planner"):
        WheelchairEnv(course="test", render_mode="rgb_array", planner="astar")


def test_rgb_array_list_collects_one_frame_a_step():
    env = gym.make(ENV_ID, course="test", render_mode="rgb_array_list")  # Gymnasium's RenderCollection
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    frames = env.render()
    assert len(frames) == 4 and all(f.shape == frames[0].shape for f in frames)
    env.close()


def test_the_vector_env_renders_the_frames_of_sync_vector_env():
    config, sim = EnvConfig(max_episode_steps=3), SimConfig(scan_noise=False)
    make = lambda: WheelchairEnv(course="test", config=config, sim_config=sim, render_mode="rgb_array")  # noqa: E731
    sync = gym.vector.SyncVectorEnv([make, make])
    batched = WheelchairVectorEnv(2, course="test", config=config, sim_config=sim, render_mode="rgb_array")
    sync.reset(seed=[4, 5]), batched.reset(seed=[4, 5])
    for _ in range(5):  # across an autoreset
        actions = np.full((2, 2), 0.5, dtype=np.float32)
        sync.step(actions), batched.step(actions)
        for a, b in zip(sync.render(), batched.render(), strict=True):
            np.testing.assert_array_equal(a, b)


def _ffmpeg_for_moviepy() -> None:
    """Skip unless moviepy can run an ffmpeg: its imageio-ffmpeg wheel's own, or the system's (``make test``
    installs moviepy's imageio-ffmpeg without the bundled binary, and Debian's ffmpeg with apt-get)."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg", reason="moviepy is not installed (the render extra)")
    try:
        imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        pytest.skip("no ffmpeg for moviepy (apt-get install ffmpeg; `make test` does it where it can)")


def test_record_video_writes_a_video_of_an_episode(tmp_path):
    _ffmpeg_for_moviepy()
    pytest.importorskip("moviepy")
    env = gym.make(ENV_ID, course="test", render_mode="rgb_array", max_episode_steps=15)
    env = gym.wrappers.RecordVideo(env, str(tmp_path / "videos"), episode_trigger=lambda episode: True,
                                   disable_logger=True)
    env.reset(seed=0)
    truncated = False
    while not truncated:
        *_, truncated, _ = env.step(np.array([0.5, 0.0], dtype=np.float32))
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000


def test_human_rendering_shows_the_frames_in_a_window(monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # no display needed
    env = gym.make(ENV_ID, course="test", render_mode="human")  # Gymnasium wraps it in HumanRendering
    assert isinstance(env, gym.wrappers.HumanRendering)
    env.reset(seed=0)
    env.step(np.array([0.5, 0.0], dtype=np.float32))
    assert env.window is not None and env.window.get_size() == env.unwrapped.render().shape[1::-1]
    env.close()
