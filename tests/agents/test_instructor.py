"""The instructor's stuck test against a plain formulation of its rule."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lad.agents.instructor import Instructor, InstructorConfig


def _reference_stuck(looks: list[np.ndarray], watched: np.ndarray, window: int, min_progress: float) -> np.ndarray:
    """Stuck: watched for more than `window` looks, within `min_progress` of the look `window` looks ago both now
    and at every look since."""
    oldest, since = looks[-window - 1], np.stack(looks[-window:])  # (B, 2), (window, B, 2)
    moved = np.hypot(*(looks[-1] - oldest).T)
    spread = np.max(np.hypot(*(since - oldest[None]).transpose(2, 0, 1)), axis=0)
    return (watched > window) & (moved < min_progress) & (spread < min_progress)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), batch=st.integers(1, 4), step=st.sampled_from([0.002, 0.02, 0.06]))
def test_stuck_is_the_rule_over_random_walks(seed, batch, step):
    rng = np.random.default_rng(seed)
    config = InstructorConfig(patience=3.0, min_progress=0.3, check_period=1.0)
    instructor = Instructor(None, config, dt=0.1)  # the stuck test never looks at the map
    position = rng.uniform(-5, 5, (batch, 3))
    instructor.reset(position)
    looks = [position[:, :2].copy() for _ in range(instructor.window)]
    watched = np.zeros(batch, dtype=np.int64)
    seen_stuck = False
    for tick in range(1, 200):
        position[:, :2] += rng.normal(0.0, step, (batch, 2))
        active = rng.random(batch) < 0.9
        stuck = instructor.stuck(position, active)
        if tick % instructor.every:
            assert not stuck.any()
            continue
        looks.append(position[:, :2].copy())
        watched += 1
        expected = _reference_stuck(looks, watched, instructor.window, config.min_progress) & active
        np.testing.assert_array_equal(stuck, expected)
        seen_stuck |= bool(stuck.any())
        for b in np.flatnonzero(stuck):  # moved on: its patience starts again there
            instructor.forget(int(b), position[b])
            for look in looks[-instructor.window:]:
                look[b] = position[b, :2]
            watched[b] = 0
    assert seen_stuck or step > 0.01
