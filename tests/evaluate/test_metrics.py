"""Assistive metrics are exact functions of a trace."""

import numpy as np
import pytest

from lad.evaluate.metrics import lad_improvement, lap_metrics, optimal_recovery, summarise
from lad.triad.trace import TICK_FIELDS, Trace


def synthetic_trace() -> Trace:
    t, b = 10, 2
    arrays = {name: np.zeros((t, b, *shape), dtype=dtype) for name, (dtype, shape) in TICK_FIELDS.items()}
    arrays["active"][:, 0] = True
    arrays["active"][:4, 1] = True
    arrays["plan_distance"][:, 0] = np.arange(t) * 0.1
    arrays["plan_distance"][:, 1] = 2.0
    arrays["plan_distance"][4:, 1] = 100.0  # after its lap: must not count
    arrays["escape"][:5, 0] = True
    arrays["intervention"][[2, 3], 1] = True
    return Trace(dt=0.1, course="c", track=(1, 2), drivers=("a", "b"), assistants=("none", "none"),
                 time=np.arange(t) * 0.1, arrays=arrays, finish_time=np.array([0.9, np.nan]))


def test_lap_metrics_by_hand():
    m = lap_metrics(synthetic_trace())
    np.testing.assert_allclose(m["lap_time"], [0.9, np.nan])
    np.testing.assert_allclose(m["path_distance"], [0.45, 2.0])
    np.testing.assert_allclose(m["escape_fraction"], [0.5, 0.0])
    np.testing.assert_allclose(m["interventions"], [0.0, 2.0])


def test_improvement_and_recovery():
    assert lad_improvement(200.0, 150.0) == pytest.approx(0.25)
    assert optimal_recovery(200.0, 150.0, 100.0) == pytest.approx(0.5)
    assert np.isnan(optimal_recovery(100.0, 90.0, 100.0))


def test_summary_is_mean_and_sample_std_over_finite_laps():
    s = summarise([1.0, 2.0, 3.0, np.nan])
    assert (s.mean, s.n) == (2.0, 3) and s.std == pytest.approx(1.0)
    assert str(s) == "2 (1)"
