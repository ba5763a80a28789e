"""DWA kernel pieces against the plain formulations they replace (bit for bit)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lad.control.rollout import path_speed_limit


def reference_path_speed_limit(local_xy, local_s, n, goal_arc, to_go, stop_before, max_speed, deceleration,
                               corner_angular_speed):
    """:func:`path_speed_limit` without its early stop: every bend before ``goal_arc`` considered."""
    cap = min(max_speed, math.sqrt(2.0 * deceleration * max(to_go - stop_before, 0.0)))
    last, previous = -1.0, 0.0
    for k in range(n - 1):
        if local_s[k] >= goal_arc:
            break
        dx, dy = local_xy[k + 1, 0] - local_xy[k, 0], local_xy[k + 1, 1] - local_xy[k, 1]
        if dx * dx + dy * dy < 1e-12:
            continue
        heading = math.atan2(dy, dx)
        if last >= 0.0:
            turn = abs((heading - previous + math.pi) % (2.0 * math.pi) - math.pi)
            bend = turn + last
            length = local_s[k + 1] - local_s[k - 1] if k >= 1 else local_s[k + 1] - local_s[k]
            if bend > 1e-3 and length > 0.0:
                v_bend = corner_angular_speed * length / bend
                cap = min(cap, math.sqrt(v_bend * v_bend + 2.0 * deceleration * local_s[k]))
            last = turn
        else:
            last = 0.0
        previous = heading
    return cap


@pytest.mark.parametrize("seed", range(20))
def test_path_speed_limit_equals_the_scan_of_every_bend(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        n = int(rng.integers(2, 40))
        turns = np.cumsum(rng.normal(0.0, rng.choice([0.05, 0.4, 2.0]), n))
        steps = rng.choice([0.2, 0.05, 0.0], n, p=[0.8, 0.1, 0.1])  # some repeated points
        xy = np.zeros((n, 2))
        xy[1:] = np.cumsum(np.c_[steps[1:] * np.cos(turns[1:]), steps[1:] * np.sin(turns[1:])], axis=0)
        xy += rng.uniform(-5, 5, 2)
        s = np.r_[0.0, np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]
        s += rng.choice([0.0, rng.uniform(0.0, 1.0)])  # the local path may start behind the pose
        args = (xy, s, n, float(rng.uniform(0.0, 8.0)), float(rng.uniform(0.0, 8.0)), float(rng.uniform(0.0, 0.3)),
                float(rng.choice([0.3, 1.0, 2.5])), float(rng.choice([0.05, 0.56, 3.0])),
                float(rng.choice([0.1, 0.5, 2.0])))
        assert path_speed_limit(*args) == reference_path_speed_limit(*args)
