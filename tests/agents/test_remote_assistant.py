"""The remote assistant: what it may see, that it drives like the perfect assistant once it knows the goal, and
that it infers the goal a driver heads for."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from lad.agents.help_policy import HelpPolicy
from lad.agents.observation import AssistantObservation, RobotObservation
from lad.agents.remote_assistant import RemoteAssistant, RemoteAssistantConfig, foresee_motion
from lad.control.dwa import DriveLimits
from lad.core.errors import ConfigError
from lad.core.geometry import polygon_segments, rectangle
from lad.sim.simulator import SimConfig, Simulator
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course
from lad.world.course import Course

ARTA = get_spec("arta")
PERFECT_HAND = RemoteAssistantConfig(latency=0.0, noise_std=0.0, notice_time=0.0)


def _t_corridor() -> Course:
    """A 2 m wide corridor east from the start into a T: one goal at the end of each arm (north, south)."""
    def loop(corners):
        return [(*a, *b) for a, b in zip(corners, corners[1:] + corners[:1], strict=True)]

    inside = [(0, 4), (8, 4), (8, 0), (10, 0), (10, 10), (8, 10), (8, 6), (0, 6)]
    outside = [(-0.2, 3.8), (7.8, 3.8), (7.8, -0.2), (10.2, -0.2), (10.2, 10.2), (7.8, 10.2), (7.8, 6.2), (-0.2, 6.2)]
    segments = loop(outside) + loop(inside[::-1])  # 0.2 m walls: the outline counter-clockwise, the hole clockwise
    return Course.from_segments(name="t-corridor", segments=np.array(segments, dtype=np.float64),
                                goals={1: [1.0, 5.0, 0.0], 2: [9.0, 8.5, np.pi / 2], 3: [9.0, 1.5, -np.pi / 2]},
                                tracks={1: (1, 2), 2: (1, 3)})


class _Sealed:
    """An observation holding only what a remote assistant may see; reading anything else fails the test."""

    def __init__(self, observation):
        self.robot, self.driver, self.help = observation.robot, observation.driver, observation.help

    def __getattr__(self, name):
        raise AssertionError(f"the remote assistant read observation.{name}")


class _SealedRemote:
    """The remote assistant behind :class:`_Sealed` observations; records its sticks and the driver's."""

    name = "remote"

    def __init__(self, inner: RemoteAssistant):
        self.inner, self.sticks, self.drivers, self.helps = inner, [], [], []

    def reset(self, batch_size, rng):
        self.inner.reset(batch_size, rng)

    def command(self, observation):
        stick = self.inner.command(_Sealed(observation))
        self.sticks.append(stick.copy())
        self.drivers.append(np.array(observation.driver))
        self.helps.append(np.array(observation.help))
        return stick

    def act(self, observation):
        return self.command(observation)[:, 1]


def _remote(course, config=None) -> RemoteAssistant:
    return RemoteAssistant(course, DriveLimits.from_spec(ARTA), ARTA, config)


@pytest.fixture(scope="module")
def corridor():
    return _t_corridor()


def test_it_sees_only_the_robot_the_stick_and_the_button_and_waits_to_notice_a_request(corridor):
    """Never the goal or the intended command (the course is all it is given; a sealed observation); and with
    the button up, or before it has noticed the request, its stick is the driver's."""
    notice = 1.0  # (latency 0: a decision made while the button was down cannot arrive after it is up)
    sealed = _SealedRemote(_remote(corridor, RemoteAssistantConfig(notice_time=notice, latency=0.0)))
    seat = Seat(driver="driver-3", assistant=sealed, help_policy=HelpPolicy(kind="threshold", path_distance=0.15))
    trace = Triad(corridor, ARTA, [seat], TriadConfig(max_lap_time=40.0)).run_lap((1, 2), seed=3)
    sticks, drivers, helps = (np.concatenate(x) for x in (sealed.sticks, sealed.drivers, sealed.helps))
    assert len(sticks) == trace.n_ticks and not helps.all() and helps.any()
    # Up to `notice` seconds into each request (and without one), the driver's own stick passes through.
    pressed_for = np.zeros(len(helps))
    for t in range(1, len(helps)):
        pressed_for[t] = pressed_for[t - 1] + trace.dt if helps[t] and helps[t - 1] else 0.0
    unnoticed = ~helps | (pressed_for < notice - 1e-9)
    np.testing.assert_array_equal(sticks[unnoticed], drivers[unnoticed])


class _Pinned:
    """``remote`` with its goal belief pinned to ``goal``, seeing only sealed observations (no goal, no intent)."""

    name = "remote"

    def __init__(self, remote, goal):
        self.remote, self.goal = remote, goal

    def reset(self, batch_size, rng):
        self.remote.reset(batch_size, rng)
        self.remote.pin([self.goal])

    def command(self, observation):
        return self.remote.command(_Sealed(observation))

    def act(self, observation):
        return self.command(observation)[:, 1]


def test_with_a_perfect_hand_and_the_goal_known_it_drives_like_the_simulated_assistant():
    """Noise, latency and notice time 0, the belief pinned to the true goal: the same commands as the simulated
    (perfect) assistant, tick by tick, and the same lap."""
    course = get_course("train-apartment")
    track = course.tracks[1][:2]
    policy = HelpPolicy(kind="always")
    config = TriadConfig(max_lap_time=120.0)
    perfect = Triad(course, ARTA, [Seat(driver="driver-3", assistant="simulated", help_policy=policy)], config)
    reference = perfect.run_lap(track, seed=1)
    remote = _remote(course, PERFECT_HAND)

    trace = Triad(course, ARTA, [Seat(driver="driver-3", assistant=_Pinned(remote, track[1]), help_policy=policy)],
                  config).run_lap(track, seed=1)
    assert np.isfinite(reference.finish_time[0])
    assert trace.finish_time[0] == pytest.approx(reference.finish_time[0], abs=0.05)
    np.testing.assert_allclose(trace.assistant[:, 0, 0], trace.intended[:, 0, 1], atol=1e-9)


def test_with_the_goal_known_its_late_hand_does_not_need_the_instructor_on_a_short_leg():
    """The goal pinned, no noise, its 0.3 s latency: driver-3 on the apartment's first leg finishes without an
    intervention. Deciding for the sensed twist held over the latency (blind to its own decisions on their
    way) swings the chair about the heading it should stop at in the turns on the spot, until the instructor
    frees it (docs/investigations/remote-assistant.md)."""
    course = get_course("train-apartment")
    track = course.tracks[1][:2]
    remote = _remote(course, RemoteAssistantConfig(latency=0.3, noise_std=0.0))

    seat = Seat(driver="driver-3", assistant=_Pinned(remote, track[1]), help_policy=HelpPolicy(kind="always"))
    trace = Triad(course, ARTA, [seat], TriadConfig(max_lap_time=60.0, record_scans=False)).run_lap(track, seed=0)
    assert np.isfinite(trace.finish_time[0])
    assert int(trace.intervention[:, 0].sum()) == 0


@pytest.mark.parametrize("track", [1, 2])
def test_on_a_two_goal_corridor_it_infers_the_goal_the_driver_heads_for_before_the_fork(corridor, track):
    """Help always (the assistant steers as soon as it is sure, so a wrong early guess could confirm itself): by
    the time the chair reaches the junction (x = 8 m, where the arms begin) it believes the driver's goal."""
    remote = _remote(corridor)
    goal = corridor.tracks[track][1]
    beliefs = []

    class Watched:
        name = "remote"

        def reset(self, batch_size, rng):
            remote.reset(batch_size, rng)

        def command(self, observation):
            stick = remote.command(_Sealed(observation))
            beliefs.append((observation.robot.poses[0, 0], remote.goal_ids[remote.guess[0]] if remote.guess[0] >= 0
                            else 0, float(remote.confidence[0])))
            return stick

        def act(self, observation):
            return self.command(observation)[:, 1]

    seat = Seat(driver="driver-1", assistant=Watched(), help_policy=HelpPolicy(kind="always"))
    trace = Triad(corridor, ARTA, [seat], TriadConfig(max_lap_time=60.0)).run_lap(corridor.tracks[track], seed=0)
    assert np.isfinite(trace.finish_time[0])
    x, guess, confidence = (np.array(v) for v in zip(*beliefs, strict=True))
    at_fork = int(np.argmax(x >= 8.0))
    assert x[at_fork] >= 8.0
    assert guess[at_fork] == goal and confidence[at_fork] > 0.5


def test_its_config_names_a_bad_value():
    with pytest.raises(ConfigError, match="commit/sure"):
        RemoteAssistantConfig(commit=0.9, sure=0.8)
    with pytest.raises(ConfigError, match="latency"):
        RemoteAssistantConfig(latency=-0.1)


def _observation(time, pose, velocity, stick):
    robot = RobotObservation(time, np.array([pose], dtype=np.float64), np.array([velocity], dtype=np.float64),
                             np.full((1, 720), np.inf), np.zeros(1, dtype=bool))
    return AssistantObservation(robot, np.array([stick], dtype=np.float64), None, np.ones(1, dtype=bool))


def test_a_late_command_meant_for_the_other_direction_of_travel_never_reaches_the_chair(corridor):
    """The driver drives forward down the corridor, the assistant (pinned, sure) steering; then the driver backs
    up. The decisions still on their way were meant for driving forward: from the tick the driver reverses, the
    chair gets the driver's own stick until the assistant's decisions for backing up arrive."""
    remote = _remote(corridor, RemoteAssistantConfig(latency=0.3, noise_std=0.0, notice_time=0.0))
    remote.reset(1, np.random.default_rng(0))
    remote.pin([2])
    forward, back = (0.6, 0.0), (-0.5, 0.4)
    outputs = []
    for tick in range(12):
        stick = forward if tick < 8 else back
        pose = (2.0 + 0.05 * tick, 5.0, 0.0)
        outputs.append(remote.command(_observation(0.1 * tick, pose, (0.3, 0.0), stick))[0])
    outputs = np.array(outputs)
    assert remote.confidence[0] == 1.0
    # While it goes forward, the assistant steers (its stick is not the driver's) ...
    assert not np.allclose(outputs[4:8], forward)
    # ... and the forward decisions arriving after the driver reversed never reach the chair.
    np.testing.assert_array_equal(outputs[8:11], np.tile(back, (3, 1)))


def test_it_foresees_the_motion_of_commands_on_their_way_as_the_simulator_moves_the_chair():
    """The pose and velocity it decides for are where the commands already sent take the chair: the simulator's
    motion (acceleration limits, arcs) in free space, over random starts and sticks."""
    rng = np.random.default_rng(3)
    n = 16
    velocities = np.stack([rng.uniform(-0.3, 1.0, n), rng.uniform(-1.0, 1.0, n)], axis=1)
    poses = np.stack([np.zeros(n), np.zeros(n), rng.uniform(-3.0, 3.0, n)], axis=1)
    twists = np.stack([ARTA.joystick_to_twist(stick) for stick in rng.uniform(-1.0, 1.0, size=(3, n, 2))])
    sim = Simulator(polygon_segments(rectangle(-50, -50, 50, 50)[::-1]), ARTA, config=SimConfig(scan_noise=False))
    observed = sim.reset(poses, velocities=velocities, seed=0)
    for twist in twists:
        observed = sim.step(twist)
    foreseen_poses, foreseen_velocities = foresee_motion(poses, velocities, twists, DriveLimits.from_spec(ARTA), 0.1)
    np.testing.assert_allclose(foreseen_velocities, observed.odometry, atol=1e-9)
    np.testing.assert_allclose(foreseen_poses, observed.poses, atol=1e-3)


def test_it_decides_for_the_pose_it_expects_when_its_decision_arrives(corridor):
    """With latency, its decision is the one a latency-free assistant takes at the pose and velocity the chair
    will have when the decision arrives (it leads its delay: before its first decision arrives, the driver's
    stick drives); with anticipation 0 it is the one for the pose it sees."""
    pose, velocity = np.array([7.0, 5.0, 0.0]), np.array([0.6, 1.0])  # turning left towards the T's north arm
    stick = (0.6, 0.0)
    twists = np.repeat(ARTA.joystick_to_twist(np.array([stick]))[None], 3, axis=0)
    foreseen, foreseen_velocity = (a[0] for a in foresee_motion(pose[None], velocity[None], twists,
                                                                  DriveLimits.from_spec(ARTA), 0.1))
    assert foreseen_velocity[1] == pytest.approx(1.0 - 3 * 0.15)  # the turn brakes at 1.5 rad/s²

    def decision(config, at, moving):
        remote = _remote(corridor, config)
        remote.reset(1, np.random.default_rng(0))
        remote.pin([2])
        for tick in range(4):  # the first decision arrives at tick 3
            out = remote.command(_observation(0.1 * tick, at, moving, stick))
            if remote.config.latency == 0.0 or tick == 3:
                return out[0]
        raise AssertionError("no decision arrived")

    late = decision(RemoteAssistantConfig(latency=0.3, noise_std=0.0, notice_time=0.0), pose, velocity)
    now_at_foreseen = decision(RemoteAssistantConfig(latency=0.0, noise_std=0.0, notice_time=0.0), foreseen,
                               foreseen_velocity)
    now_at_seen = decision(RemoteAssistantConfig(latency=0.0, noise_std=0.0, notice_time=0.0), pose, velocity)
    np.testing.assert_allclose(late, now_at_foreseen, atol=1e-9)
    unled = decision(RemoteAssistantConfig(latency=0.3, anticipation=0.0, noise_std=0.0, notice_time=0.0), pose,
                     velocity)
    np.testing.assert_allclose(unled, now_at_seen, atol=1e-9)
    assert not np.allclose(now_at_foreseen, now_at_seen)


def test_it_yields_to_a_driver_who_pushes_against_its_steering_for_a_while(corridor):
    """Up the T's north arm, sure of the way, it steers; a brief push of the driver's stick against its own (a
    jerk, a tremor) changes nothing, a sustained one gets the driver the steering back within about
    ``resist_window + yield_time``, and it takes the steering again only gradually once the push stops. With
    ``resist_threshold`` inf it never yields."""
    def run(config, pushes):
        remote = _remote(corridor, config)
        remote.reset(1, np.random.default_rng(0))
        outputs, shares = [], []
        for tick, push in enumerate(pushes):
            stick = (0.6, 0.6 if push else 0.0)  # the push: a left turn into the wall, against its straight ahead
            pose = (9.0, 5.0 + 0.04 * tick, np.pi / 2)
            outputs.append(remote.command(_observation(0.1 * tick, pose, (0.4, 0.0), stick))[0])
            shares.append(remote.share[0])
        return np.array(outputs), np.array(shares)

    config = RemoteAssistantConfig(latency=0.0, noise_std=0.0, notice_time=0.0, resist_threshold=0.3)
    never = replace(config, resist_threshold=float("inf"))
    drive, pushed = [False] * 30, (0.6, 0.6)  # 3 s up the arm: sure the driver goes north
    brief = drive + [True] * 4 + [False] * 10
    np.testing.assert_array_equal(run(config, brief)[1], run(never, brief)[1])  # a 0.4 s push is no resistance
    outputs, shares = run(config, drive + [True] * 30 + [False] * 20)
    assert shares[29] > 0.9  # it steered before the push
    # After 2 s of pushing it has let go: the chair gets the driver's stick.
    np.testing.assert_allclose(outputs[50:60], np.tile(pushed, (10, 1)), atol=1e-12)
    assert shares[59] == 0.0
    # Once the push stops it takes the steering back, gradually.
    assert 0.0 < shares[79] < 0.7 * shares[29]
    outputs, _ = run(never, drive + [True] * 30)
    assert np.abs(outputs[50:60, 1] - pushed[1]).min() > 0.3


def _three_goal_t() -> Course:
    """The T of :func:`_t_corridor` with a second goal half-way up the north arm: two goals share a way."""
    t = _t_corridor()
    goals = {g: pose.as_array() for g, pose in t.goals.items()} | {4: np.array([9.0, 7.0, np.pi / 2])}
    return Course.from_segments(name="t-three", segments=t.segments, goals=goals, tracks={1: (1, 2)})


def test_following_the_way_it_steers_down_the_arm_most_of_its_belief_takes(monkeypatch):
    """At the T's junction it believes the south goal most (0.4) but the two north goals together more (0.3 +
    0.3). Guessing the single most probable goal it leaves the steering to the driver (0.4 is below ``commit``);
    following the way it guesses a north goal and steers up the north arm with the share of 0.6."""
    course = _three_goal_t()

    def run(follow_way):
        remote = _remote(course, replace(PERFECT_HAND, follow_way=follow_way))
        remote.reset(1, np.random.default_rng(0))
        belief = np.zeros((1, len(remote.goal_ids)))
        belief[0, list(remote.goal_ids).index(3)] = 0.4  # south
        belief[0, list(remote.goal_ids).index(2)] = belief[0, list(remote.goal_ids).index(4)] = 0.3  # north
        belief[0, list(remote.goal_ids).index(1)] = 0.0
        monkeypatch.setattr(remote.inference, "update", lambda *args, **kwargs: belief)
        stick = remote.command(_observation(5.0, (9.0, 5.0, 0.0), (0.0, 0.0), (0.0, 0.0)))[0]
        return int(remote.goal_ids[remote.guess[0]]), float(remote.share[0]), stick

    guess, share, _ = run(False)
    assert (guess, share) == (3, 0.0)
    guess, share, stick = run(True)
    assert guess in (2, 4)
    assert share == pytest.approx((0.6 - 0.5) / (0.8 - 0.5))
    assert stick[1] > 0.0  # facing east at the junction: a left turn, up the north arm
