"""The observations' fast constructors make what their dataclass constructors make."""

import dataclasses

import numpy as np
import pytest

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
