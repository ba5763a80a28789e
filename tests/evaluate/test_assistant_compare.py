"""The assistant comparison's statistics and verdicts, and the diagnosis' classification, on made-up laps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from lad.evaluate.assistant_compare import ASSISTANTS, Comparison, summarise_cell, verdicts, welch_less
from lad.evaluate.assistant_diagnosis import BeliefTrace, classify_interventions
from lad.evaluate.metrics import METRICS
from lad.triad.trace import Trace


def test_welch_less_is_one_sided_in_the_stated_direction():
    rng = np.random.default_rng(0)
    low, high = rng.normal(1.0, 0.1, 10), rng.normal(2.0, 0.1, 10)
    assert welch_less(low, high) < 0.001
    assert welch_less(high, low) > 0.999
    assert welch_less(low, low + rng.normal(0, 0.01, 10)) > 0.05


def test_a_cell_has_the_t_interval_of_its_finite_values():
    values = np.array([1.0, 2.0, 4.0, np.nan])
    cell = summarise_cell(values)
    assert cell.n == 3 and cell.mean == pytest.approx(7 / 3)
    assert cell.ci95 == pytest.approx(stats.t.ppf(0.975, 2) * np.std(values[:3], ddof=1) / np.sqrt(3))


def _comparison(remote_shift: dict[str, float], laps: int = 10) -> Comparison:
    rng = np.random.default_rng(1)
    base = {"lap_time": 500.0, "path_distance": 0.3, "escape_fraction": 0.3, "interventions": 6.0}
    perfect = {"lap_time": 200.0, "path_distance": 0.1, "escape_fraction": 0.0, "interventions": 0.0}
    cells = {}
    for a in ASSISTANTS:
        cells[a] = {}
        for m in METRICS:
            centre = {"none": base[m], "remote": base[m] * remote_shift[m], "simulated": perfect[m]}[a]
            cells[a][m] = centre + rng.normal(0.0, 0.02 * base[m], laps)
    return Comparison("made-up", (1, 2), ("driver-x",), laps, 0, 900.0, {"driver-x": cells},
                      {"driver-x": dict.fromkeys(ASSISTANTS, laps)})


def test_the_verdicts_count_improvements_worsenings_and_the_gap_to_the_perfect_assistant():
    verdict = verdicts(_comparison({"lap_time": 0.8, "path_distance": 0.7, "escape_fraction": 1.0,
                                    "interventions": 1.3}))["driver-x"]
    assert verdict["improves"] == ["lap_time", "path_distance"]
    assert verdict["worsens"] == ["interventions"]
    assert set(verdict["worse_than_simulated"]) == set(METRICS)


def test_an_unfinished_lap_counts_as_the_cap_in_the_tests():
    comparison = _comparison(dict.fromkeys(METRICS, 1.0))
    comparison.values["driver-x"]["remote"]["lap_time"][:] = np.nan  # every remote lap cut off at 900 s
    assert "lap_time" in verdicts(comparison)["driver-x"]["worsens"]


def _trace(n: int, goal: int, pose_xy, assistant, intended, executed, intervention_tick: int) -> Trace:
    arrays = {
        "intervention": np.zeros((n, 1), bool), "goal": np.full((n, 1), goal, np.int32),
        "help": np.ones((n, 1), bool), "assistant": np.asarray(assistant, float).reshape(n, 1, 1),
        "intended": np.asarray(intended, float).reshape(n, 1, 2),
        "executed": np.asarray(executed, float).reshape(n, 1, 2),
        "pose": np.tile(np.array([*pose_xy, 0.0]), (n, 1, 1)),
    }
    arrays["intervention"][intervention_tick, 0] = True
    return Trace(0.1, "made-up", (1, 2), ("driver-x",), ("remote",), np.arange(n) * 0.1, arrays, np.array([np.nan]))


@pytest.mark.parametrize("case", ["wrong_goal", "stuck_at_goal", "latency_oscillation", "driver_alone"])
def test_each_cause_is_named_from_the_window_before_the_intervention(case):
    n = 120
    goals = {2: np.array([5.0, 5.0, 0.0]), 3: np.array([20.0, 5.0, 0.0])}
    steady = np.tile([0.5, 0.2], (n, 1))
    guess, share, xy, assistant = np.full((n, 1), 2), np.ones((n, 1)), (0.0, 0.0), np.full(n, 0.2)
    if case == "wrong_goal":
        guess[:] = 3
    elif case == "stuck_at_goal":
        xy = (5.5, 5.0)
    elif case == "latency_oscillation":
        assistant = np.where(np.arange(n) % 4 < 2, 0.6, -0.6)
    else:
        share[:] = 0.0
    trace = _trace(n, 2, xy, assistant, steady, steady, n - 1)
    beliefs = BeliefTrace(guess, np.ones((n, 1)), share)
    diagnosis = classify_interventions(trace, beliefs, goals)
    assert [i.cause for i in diagnosis.interventions] == [case]
    assert diagnosis.counts[case] == 1 and sum(diagnosis.counts.values()) == 1


def test_a_record_reads_back_as_the_same_comparison():
    from lad.evaluate.assistant_compare import comparison_from_records, comparison_record, comparison_table

    comparison = _comparison({"lap_time": 0.8, "path_distance": 0.7, "escape_fraction": 1.0, "interventions": 1.3})
    comparison.values["driver-x"]["remote"]["lap_time"][0] = np.nan
    again = comparison_from_records([comparison_record(comparison)])
    assert comparison_table(again) == comparison_table(comparison)
    np.testing.assert_array_equal(again.values["driver-x"]["remote"]["lap_time"],
                                  comparison.values["driver-x"]["remote"]["lap_time"])
