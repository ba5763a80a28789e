"""The optimal driver's sweep over tracks and seeds (``lad bench driver``): outcomes, counts, the command."""

from __future__ import annotations

import math

import pytest

from lad.agents.instructor import InstructorConfig
from lad.core.errors import ConfigError
from lad.evaluate.driver_sweep import LapOutcome, summarise, sweep_driver
from lad.triad.loop import TriadConfig

SHORT = TriadConfig(max_lap_time=20.0)


def test_every_track_and_seed_is_driven_once_in_order():
    outcomes = sweep_driver(["test"], range(3, 5), workers=1, config=SHORT)
    assert [(o.course, o.track, o.seed) for o in outcomes] == [("test", 1, 3), ("test", 1, 4), ("test", 2, 3),
                                                               ("test", 2, 4)]
    # 20 s is far too short for a lap of the test course (about 210 s): every lap is over time, none clean.
    assert not any(o.finished or o.clean for o in outcomes) and all(math.isnan(o.lap_time) for o in outcomes)


def test_worker_processes_give_the_same_outcomes():
    # Whole laps (about 210 s and 240 s of driving), so that the lap times are numbers to compare.
    in_workers = sweep_driver(["test"], [0], workers=2)
    assert in_workers == sweep_driver(["test"], [0], workers=1)
    assert all(o.finished for o in in_workers)


def test_interventions_are_counted_with_the_goals_they_happened_on():
    # An instructor who finds everyone stuck (50 m within 2 s) steps in every few seconds.
    impatient = TriadConfig(max_lap_time=20.0, instructor=InstructorConfig(patience=2.0, min_progress=50.0))
    (outcome, *_) = sweep_driver(["test"], [0], workers=1, config=impatient)
    assert outcome.interventions >= 3 and outcome.intervention_goals and not outcome.clean


def test_the_summary_counts_per_track_and_in_all():
    laps = [LapOutcome("a", 1, 0, 100.0, 0, 0, ()), LapOutcome("a", 1, 1, math.nan, 2, 0, (4,)),
            LapOutcome("b", 2, 0, 50.0, 0, 3, ())]
    rows = summarise(laps)
    assert [(r["course"], r["track"], r["laps"], r["not_clean"], r["seeds_not_clean"]) for r in rows] == [
        ("a", 1, 2, 1, [1]), ("b", 2, 1, 1, [0]), ("all", "", 3, 2, [])]
    assert rows[0]["mean_lap_time"] == 100.0 and rows[0]["over_time"] == 1 and rows[-1]["interventions"] == 2
    assert rows[-1]["contact_ticks"] == 3 and rows[-1]["mean_lap_time"] == 75.0


def test_no_seed_is_refused():
    with pytest.raises(ConfigError):
        sweep_driver(["test"], [], workers=1)


def test_a_disability_file_drives_instead_of_the_optimal_driver(tmp_path):
    path = tmp_path / "weak-left.yaml"
    path.write_text("name: weak-left\ndescription: turns right when asked to go left\ncomponents:\n"
                    "  - {kind: right-turn, strength: 0.8}\n  - {kind: noise, linear_std: 0.1, angular_std: 0.3}\n")
    config = TriadConfig(max_lap_time=300.0)
    optimal = sweep_driver(["test"], [0], workers=1, config=config)
    disabled = sweep_driver(["test"], [0], workers=1, config=config, driver=str(path))
    assert all(o.finished for o in optimal)
    assert [(o.course, o.track, o.seed) for o in disabled] == [(o.course, o.track, o.seed) for o in optimal]
    assert [o.lap_time for o in disabled] != [o.lap_time for o in optimal]


def test_a_bad_driver_is_refused_before_any_lap(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\ncomponents:\n  - {kind: tremor, frequency_hz: 12}\n")
    with pytest.raises(Exception, match="frequency_hz"):
        sweep_driver(["test"], [0], workers=2, config=SHORT, driver=str(path))
    with pytest.raises(Exception, match="driver-9"):
        sweep_driver(["test"], [0], workers=2, config=SHORT, driver="driver-9")
