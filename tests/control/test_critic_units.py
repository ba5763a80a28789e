"""DWA critics as units: registered by name, a new one is one function plus its weight, and it changes the choice;
the kernel's score of each critic is that critic's function called alone."""

from typing import NamedTuple

import numba as nb
import numpy as np
import pytest

from lad.control.critics import BUILT_IN, CRITIC_REGISTRY, CRITICS, Critic, Rollout, critic_table, register_critic
from lad.control.critics.scoring import score_critics
from lad.control.dwa import DriveLimits, DWAConfig, DWAController
from lad.core.errors import ConfigError, NotFoundError
from lad.core.geometry import polygon_segments, rectangle, solid_outline
from lad.world.grid import OccupancyGrid

LIMITS = DriveLimits(max_linear_speed=1.0, max_reverse_speed=0.5, max_angular_speed=1.0,
                     max_linear_acceleration=0.8, max_angular_acceleration=1.5,
                     footprint=rectangle(-0.3, -0.34, 0.8, 0.34))


class TurnsLeftParams(NamedTuple):
    free_rate: float = 0.0  # [rad/s] of left turn that costs nothing


@nb.njit
def turns_left(rollout, params):
    """[rad/s] of left turn beyond params.free_rate: a critic that dislikes turning left."""
    return max(rollout.w - params.free_rate, 0.0)


TURNS_LEFT = register_critic(Critic("test_turns_left", turns_left, TurnsLeftParams))


@pytest.fixture(scope="module")
def room():
    walls = np.vstack([solid_outline(rectangle(-1.2, -2.2, 9.2, 2.2)),
                       polygon_segments(rectangle(-1, -2, 9, 2)[::-1])])
    return OccupancyGrid.from_segments(walls)


def _command(room, config):
    dwa = DWAController(room, LIMITS, config)
    goal = np.array([[3.0, 1.0, 0.3]])
    result = dwa.compute(np.zeros((1, 3)), np.array([[0.3, 0.0]]), [np.array([[0.0, 0.0], [3.0, 1.0]])], goal)
    return result


def test_the_built_in_critics_are_registered_by_name_with_the_configs_weights():
    assert CRITICS == tuple(c.name for c in BUILT_IN)
    defaults = DWAConfig()
    for critic in BUILT_IN:
        assert CRITIC_REGISTRY.get(critic.name) is critic
        assert getattr(defaults, critic.name) == critic.default_weight


def test_a_critic_added_in_a_test_file_changes_the_choice(room):
    plain = _command(room, DWAConfig())
    assert plain.commands[0, 1] > 0.0  # the path bends left: the controller turns left
    assert plain.critic_names == CRITICS
    steered = _command(room, DWAConfig(critics={"test_turns_left": 50.0}))
    assert steered.commands[0, 1] <= 0.0  # the new critic outweighs the path's pull
    assert steered.critic_names == (*CRITICS, "test_turns_left")
    debrief = steered.debrief()
    assert debrief["test_turns_left"] == 0.0 and set(debrief) == {*CRITICS, "test_turns_left"}
    # Weighted 0 it scores but cannot change the choice; the built-in critics' scores are unchanged by it.
    silent = _command(room, DWAConfig(critics={"test_turns_left": 0.0}))
    np.testing.assert_array_equal(silent.commands, plain.commands)
    np.testing.assert_array_equal(silent.critic_costs[:, :len(CRITICS)], plain.critic_costs)
    assert silent.critic_costs[0, -1] == pytest.approx(plain.commands[0, 1])


def _situations(rng, n):
    """``n`` random wheelchairs in the room: poses, velocities, paths bending towards goals."""
    poses = np.c_[rng.uniform(-0.3, 6.0, n), rng.uniform(-1.2, 1.2, n), rng.uniform(-np.pi, np.pi, n)]
    velocities = np.c_[rng.uniform(-0.3, 0.8, n), rng.uniform(-0.8, 0.8, n)]
    goals = np.c_[rng.uniform(0.0, 8.0, n), rng.uniform(-1.3, 1.3, n), rng.uniform(-np.pi, np.pi, n)]
    bends = np.c_[rng.uniform(0.0, 8.0, n), rng.uniform(-1.3, 1.3, n)]
    paths = [np.array([p[:2], m, g[:2]]) for p, m, g in zip(poses, bends, goals, strict=True)]
    return poses, velocities, paths, goals


@pytest.mark.parametrize("weights", [
    {},  # the defaults: forward-point critics off, scored for the chosen sample only
    {"path_align": 1.0, "goal_align": 0.5, "path_angle": 0.3, "critics": {"test_turns_left": 0.7}},
])
def test_the_kernels_score_of_each_critic_is_that_critic_called_alone(room, weights):
    config = DWAConfig(**weights)
    dwa = DWAController(room, LIMITS, config)
    critics = [CRITIC_REGISTRY.get(name) for name in config.critic_names]
    params = [c.parameters(config, LIMITS) for c in critics]
    result = dwa.compute(*_situations(np.random.default_rng(3), 60))
    scored = 0
    for b in range(len(result.commands)):
        rollout = result.rollout(b)
        if rollout is None:
            assert np.isnan(result.critic_costs[b]).all()
            continue
        scored += 1
        alone = [critic.score(rollout, p) for critic, p in zip(critics, params, strict=True)]
        assert result.critic_costs[b].tolist() == alone, f"wheelchair {b}"
        total = 0.0
        for weight, cost in zip(config.weights, alone, strict=True):
            total += weight * cost
        assert result.cost[b] == total
    assert scored >= 40  # most of them drive, turning on the spot or following their path
    assert {bool(result.rollout(b).on_the_spot) for b in range(60) if result.rollout(b) is not None} == {False, True}


def test_the_score_step_is_its_critics_over_random_rollouts():
    """The kernel's score step (compiled for the table's critics) against the same step in Python: each critic
    with its own parameters (prefer_forward's max_reverse_speed, from the limits, scores the reversing ones)."""
    config = DWAConfig(path_align=1.0, goal_align=0.5, path_angle=0.3, critics={"test_turns_left": 0.7})
    critics = [CRITIC_REGISTRY.get(name) for name in config.critic_names]
    table = critic_table(critics, config.weights, config, LIMITS)
    kernel = nb.njit(lambda table, rollout, raw: score_critics(table, rollout, raw))
    rng = np.random.default_rng(0)
    for _ in range(300):
        values = rng.normal(0.0, 2.0, len(Rollout._fields))
        rollout = Rollout.from_row([v if name not in ("on_the_spot", "forward_known") else rng.random() < 0.5
                                    for name, v in zip(Rollout._fields, values, strict=True)])
        raw_kernel, raw_python = np.empty(len(critics)), np.empty(len(critics))
        assert kernel(table, rollout, raw_kernel) == score_critics(table, rollout, raw_python)
        assert raw_kernel.tolist() == raw_python.tolist()
        reverse_fraction = -rollout.v / LIMITS.max_reverse_speed if rollout.v < 0.0 else 0.0
        assert raw_kernel[CRITICS.index("prefer_forward")] == reverse_fraction


def test_critic_names_are_checked():
    with pytest.raises(ValueError, match="already registered"):
        register_critic(Critic("test_turns_left", turns_left, TurnsLeftParams))
    with pytest.raises(NotFoundError, match="test_turns_left"):
        DWAConfig(critics={"no_such_critic": 1.0})
    with pytest.raises(ConfigError, match="path_dist"):
        DWAConfig(critics={"path_dist": 1.0})  # a built-in one is weighted by its own field
    with pytest.raises(ConfigError, match="test_turns_left"):
        DWAConfig(critics={"test_turns_left": -1.0})
    with pytest.raises(ValueError, match="identifier"):
        Critic("turns__left", turns_left, TurnsLeftParams)
    with pytest.raises(TypeError, match="@nb.njit"):
        Critic("plain_python", turns_left.py_func, TurnsLeftParams)
    with pytest.raises(TypeError, match="NamedTuple"):
        Critic("float_params", turns_left, float)
    wrong = Critic("test_wrong_params", turns_left, TurnsLeftParams, lambda config, limits: (0.0,))
    with pytest.raises(TypeError, match="TurnsLeftParams"):
        wrong.parameters(DWAConfig(), LIMITS)
