"""DWA critics as units: registered by name, a new one is one function plus its weight, and it changes the choice."""

import numba as nb
import numpy as np
import pytest

from lad.control.critics import BUILT_IN, CRITIC_REGISTRY, CRITICS, Critic, register_critic
from lad.control.dwa import DriveLimits, DWAConfig, DWAController
from lad.core.errors import ConfigError, NotFoundError
from lad.core.geometry import polygon_segments, rectangle, solid_outline
from lad.world.grid import OccupancyGrid

LIMITS = DriveLimits(max_linear_speed=1.0, max_reverse_speed=0.5, max_angular_speed=1.0,
                     max_linear_acceleration=0.8, max_angular_acceleration=1.5,
                     footprint=rectangle(-0.3, -0.34, 0.8, 0.34))


@nb.njit
def turns_left(rollout, params):
    """[rad/s] of left turn beyond params[0]: a critic that dislikes turning left."""
    return max(rollout.w - params[0], 0.0)


TURNS_LEFT = register_critic(Critic("test_turns_left", turns_left, params=lambda config, limits: (0.0,)))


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


def test_critic_names_are_checked():
    with pytest.raises(ValueError, match="already registered"):
        register_critic(Critic("test_turns_left", turns_left))
    with pytest.raises(NotFoundError, match="test_turns_left"):
        DWAConfig(critics={"no_such_critic": 1.0})
    with pytest.raises(ConfigError, match="path_dist"):
        DWAConfig(critics={"path_dist": 1.0})  # a built-in one is weighted by its own field
    with pytest.raises(ConfigError, match="test_turns_left"):
        DWAConfig(critics={"test_turns_left": -1.0})
