"""The issue's end-to-end properties of the simulated triadic interaction (slow: whole laps of every track).

Run with `make test-all` (or `pytest -m slow`).
"""

import numpy as np
import pytest

from lad.agents.disabilities import list_disabilities
from lad.agents.help_policy import HelpPolicy
from lad.evaluate.metrics import lap_metrics, optimal_recovery
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad
from lad.world.catalogue import get_course, list_courses

pytestmark = pytest.mark.slow
LAPS = 5


def _names(entries):
    return [getattr(e, "name", e) for e in entries]


@pytest.mark.parametrize("name", _names(list_courses()))
def test_optimal_driver_finishes_every_track_without_intervention_or_contact(name):
    course = get_course(name)
    triad = Triad(course, get_spec("arta"), [Seat()])
    for number, track in course.tracks.items():
        trace = triad.run_lap(track, seed=number)
        assert np.isfinite(trace.finish_time[0]), f"{name} track {number}: lap not finished"
        assert not trace.intervention.any(), f"{name} track {number}: the instructor had to step in"
        assert not trace.contact.any(), f"{name} track {number}: contact"


@pytest.fixture(scope="module")
def test_course_laps():
    """5 laps each of the optimal driver, every catalogue disability, and each disability with help."""
    course = get_course("test")
    drivers = _names(list_disabilities())
    seats = [Seat()] * LAPS
    for d in drivers:
        seats += [Seat(driver=d)] * LAPS
        seats += [Seat(driver=d, assistant="simulated", help_policy=HelpPolicy(kind="always"))] * LAPS
    trace = Triad(course, get_spec("arta"), seats).run_lap(course.tracks[1], seed=0)
    metrics = lap_metrics(trace)
    groups = {"optimal": slice(0, LAPS)}
    for i, d in enumerate(drivers):
        groups[d] = slice(LAPS * (1 + 2 * i), LAPS * (2 + 2 * i))
        groups[d + "+help"] = slice(LAPS * (2 + 2 * i), LAPS * (3 + 2 * i))
    return drivers, {g: {m: v[s] for m, v in metrics.items()} for g, s in groups.items()}


def test_each_disability_makes_lap_time_and_path_distance_worse(test_course_laps):
    drivers, laps = test_course_laps
    optimal = laps["optimal"]
    for d in drivers:
        time = np.nan_to_num(laps[d]["lap_time"], nan=1e9)  # an unfinished lap is worse than any
        assert time.mean() > optimal["lap_time"].mean(), d
        assert laps[d]["path_distance"].mean() > optimal["path_distance"].mean(), d


def test_ask_for_help_with_the_simulated_assistant_recovers_90_percent_of_the_lap_time(test_course_laps):
    drivers, laps = test_course_laps
    optimal = laps["optimal"]["lap_time"].mean()
    for d in drivers:
        disabled = np.nan_to_num(laps[d]["lap_time"], nan=600.0).mean()
        helped = np.nan_to_num(laps[d + "+help"]["lap_time"], nan=600.0).mean()
        assert optimal_recovery(disabled, helped, optimal) >= 0.9, (d, disabled, helped, optimal)
