"""The gaze's lookahead target and the help policy's obstacle distance against plain-numpy references."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lad.agents.gaze import lookahead_yaw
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
