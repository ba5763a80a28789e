"""The gaze's lookahead target and step, and the help policy's obstacle distance, against plain-numpy references."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lad.agents.gaze import GazeConfig, GazeState, gaze_tick, lookahead_yaw, observed_gaze, step_gaze
from lad.agents.help_policy import nearest_reading


def _reference_yaw(poses, paths, goals, ahead):
    targets = goals[:, :2].copy()
    for b, path in enumerate(paths):
        if path is not None and len(path) > 1:
            nearest = int(np.argmin(np.einsum("kd,kd->k", path - poses[b, :2], path - poses[b, :2])))
            targets[b] = path[min(nearest + ahead, len(path) - 1)]
    d = targets - poses[:, :2]
    return (np.arctan2(d[:, 1], d[:, 0]) - poses[:, 2] + np.pi) % (2 * np.pi) - np.pi


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), batch=st.integers(1, 5), ahead=st.integers(0, 20))
def test_lookahead_yaw_is_the_reference_bit_for_bit(seed, batch, ahead):
    rng = np.random.default_rng(seed)
    poses = rng.uniform(-5, 5, (batch, 3))
    goals = rng.uniform(-5, 5, (batch, 3))
    paths = [None if rng.random() < 0.2 else np.cumsum(rng.normal(0, 0.1, (int(rng.integers(1, 40)), 2)), axis=0)
             for _ in range(batch)]
    np.testing.assert_array_equal(lookahead_yaw(poses, paths, goals, ahead), _reference_yaw(poses, paths, goals, ahead))


def _reference_gaze(state, config, time, dt, target_yaw, scans, draws):
    valid = np.where(np.isnan(scans), np.inf, scans)
    nearest, k_near = valid.min(axis=1), valid.argmin(axis=1)  # the first nearest channel
    due = (nearest < config.glance_distance) & (time >= state.glance_until) & (draws < config.glance_rate * dt)
    until = np.where(due, time + config.glance_duration, state.glance_until)
    glance = np.where(due, (2 * np.pi * k_near / scans.shape[1] + np.pi) % (2 * np.pi) - np.pi, state.glance_yaw)
    goal = np.where(time < until, glance, target_yaw)
    goal = np.clip((goal + np.pi) % (2 * np.pi) - np.pi, -config.max_yaw, config.max_yaw)
    alpha = float(1.0 - np.exp(-dt / config.time_constant))
    return state.yaw + alpha * (goal - state.yaw), until, glance


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), batch=st.integers(1, 5))
def test_step_gaze_is_the_reference_bit_for_bit(seed, batch):
    rng = np.random.default_rng(seed)
    config = GazeConfig(glance_rate=float(rng.choice([0.4, 8.0])), glance_distance=float(rng.uniform(0.5, 3.0)))
    state = GazeState(rng.uniform(-2, 2, batch), np.where(rng.random(batch) < 0.5, -np.inf, rng.uniform(0, 10, batch)),
                      rng.uniform(-3, 3, batch))
    scans = rng.uniform(0.1, 5.0, (batch, 720))
    scans[rng.random(scans.shape) < 0.2] = np.inf
    scans[rng.random(scans.shape) < 0.1] = np.nan
    time, target = float(rng.uniform(0, 10)), rng.uniform(-4, 4, batch)
    stepped = step_gaze(state, config, time=time, dt=0.1, target_yaw=target, scans=scans, rng=np.random.default_rng(1))
    expected = _reference_gaze(state, config, time, 0.1, target, scans, np.random.default_rng(1).random(batch))
    for got, want in zip((stepped.yaw, stepped.glance_until, stepped.glance_yaw), expected, strict=True):
        np.testing.assert_array_equal(got, want)
    assert stepped.yaw is not state.yaw and stepped.glance_until is not state.glance_until


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), batch=st.integers(1, 4), noise=st.sampled_from([0.0, 0.03]))
def test_gaze_tick_is_the_three_steps_bit_for_bit(seed, batch, noise):
    rng = np.random.default_rng(seed)
    config = GazeConfig(glance_rate=float(rng.choice([0.4, 8.0])), noise_std=noise)
    state = GazeState(rng.uniform(-2, 2, batch), np.where(rng.random(batch) < 0.5, -np.inf, rng.uniform(0, 10, batch)),
                      rng.uniform(-3, 3, batch))
    poses, goals = rng.uniform(-5, 5, (batch, 3)), rng.uniform(-5, 5, (batch, 3))
    paths = [None if rng.random() < 0.2 else np.cumsum(rng.normal(0, 0.1, (int(rng.integers(1, 40)), 2)), axis=0)
             for _ in range(batch)]
    scans = rng.uniform(0.1, 5.0, (batch, 720))
    scans[rng.random(scans.shape) < 0.2] = np.inf
    time = float(rng.uniform(0, 10))
    draws_a, draws_b = np.random.default_rng(seed + 1), np.random.default_rng(seed + 1)
    target = lookahead_yaw(poses, paths, goals, 7)
    want = step_gaze(state, config, time=time, dt=0.1, target_yaw=target, scans=scans, rng=draws_a)
    want_seen = observed_gaze(want, config, draws_a)
    got, seen = gaze_tick(state, config, poses=poses, paths=paths, goals=goals, ahead=7, time=time, dt=0.1,
                          scans=scans, rng=draws_b)
    for a, b in ((got.yaw, want.yaw), (got.glance_until, want.glance_until), (got.glance_yaw, want.glance_yaw),
                 (seen, want_seen)):
        np.testing.assert_array_equal(a, b)
    assert draws_a.random() == draws_b.random()  # the same draws were taken


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), batch=st.integers(1, 4))
def test_nearest_reading_ignores_invalid_and_no_return(seed, batch):
    rng = np.random.default_rng(seed)
    scans = rng.uniform(0.05, 10.0, (batch, 720))
    scans[rng.random(scans.shape) < 0.3] = np.inf
    scans[rng.random(scans.shape) < 0.1] = np.nan
    scans[rng.random(batch) < 0.3] = np.nan  # a scan with no valid reading at all
    expected = np.min(np.where(np.isfinite(scans), scans, np.inf), axis=1)
    np.testing.assert_array_equal(nearest_reading(scans), expected)
