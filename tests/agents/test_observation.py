"""The observations' and the gaze state's fast constructors make what their dataclass constructors make."""

import dataclasses

import numpy as np
import pytest

from lad.agents.gaze import GazeState
from lad.agents.observation import AssistantObservation, RobotObservation


def test_observations_made_fast_are_the_dataclasses_the_constructors_make():
    arrays = (np.zeros((1, 3)), np.zeros((1, 2)), np.full((1, 720), np.inf), np.zeros(1, dtype=bool))
    fast, slow = RobotObservation.of(0.3, *arrays), RobotObservation(0.3, *arrays)
    assert type(fast) is RobotObservation and vars(fast) == vars(slow) and repr(fast) == repr(slow)
    stick = np.zeros((1, 2))
    for args in ((fast, stick, stick), (fast, stick)):
        seen, want = AssistantObservation.of(*args), AssistantObservation(*args)
        assert type(seen) is AssistantObservation and vars(seen) == vars(want) and repr(seen) == repr(want)
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.time = 1.0


def test_a_gaze_state_made_fast_is_the_one_the_constructor_makes():
    rows = tuple(np.arange(6.0).reshape(3, 2))  # (the same objects to both: vars compare them by identity)
    fast, slow = GazeState.of(*rows), GazeState(*rows)
    assert type(fast) is GazeState and vars(fast) == vars(slow) and repr(fast) == repr(slow)
    with pytest.raises(dataclasses.FrozenInstanceError):
        fast.yaw = rows[1]
