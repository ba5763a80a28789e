"""How disabled a simulated driver is, measured: unassisted laps beside the optimal driver's (issue 15).

The *severity ratio* of a lap is the disabled driver's unassisted lap time divided by the optimal driver's lap
time on the same track with the same seed, in the same chair of the run (the thesis' disabled drivers took
1.7–1.8×). Beside it come the instructor's interventions per lap and the escape fraction
(:mod:`lad.evaluate.metrics`). A lap still running at the *cap*, ``cap_factor`` × the track's mean optimal lap
time (4× by default), is cut off and counted with the cap as its lap time (censored), never dropped: a driver so
slow that most laps hit the cap reads as a ratio near the cap factor, not as the few laps it finished.

The laps of a track are one run of ``laps`` wheelchairs side by side with one seed, as ``lad drive --laps``
drives them (ARTA by default, no assistant, help never asked for); the optimal driver's run with the same seed
gives each chair's denominator. The courses are the built-in training and validation courses
(:data:`SEVERITY_ROLES`), never the test course: the thesis' tables are measured there and a severity tuned on
it would be fitted to it.

:func:`measure_severity` drives the laps (spread over worker processes, one track per job);
:mod:`lad.evaluate.severity_calibration` searches the one amplitude scale that brings a disability to a ratio.

Example:
    >>> from lad.agents.disabilities import get_disability
    >>> laps = measure_severity(get_disability("driver-1"), ["train-office"], 2, seed=0, workers=1,
    ...                         tracks={"train-office": [2]})  # doctest: +SKIP
    >>> summarise_severity(laps)[-1]["ratio"]  # doctest: +SKIP
    {'mean': ..., 'std': ...}
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from lad.agents.disability import Composite
from lad.core.errors import ConfigError, InputError, LadError
from lad.evaluate.metrics import escape_fraction, interventions, summarise
from lad.triad.loop import Seat, Triad, TriadConfig

SEVERITY_ROLES = ("train", "validation")  # the course roles severity is measured on (never "test")
CAP_FACTOR = 4.0  # a lap is cut off at this many times the optimal driver's mean lap time on its track
OPTIMAL_CAP = 900.0  # [s] the optimal driver's own lap cap (its laps take 200–590 s here, see lad bench driver)


@dataclass(frozen=True)
class SeverityLap:
    """One unassisted lap of a disabled driver beside the optimal driver's lap in the same chair of the same run."""

    course: str
    track: int
    seed: int  # the run's seed
    chair: int  # the wheelchair's index in the run (the laps of a track are driven side by side)
    optimal_time: float  # [s] the optimal driver's lap time in this chair of the run with this seed
    cap: float  # [s] the run's cap: cap_factor × the mean optimal lap time of the track's laps
    lap_time: float  # [s] the disabled driver's lap time; the cap when censored
    censored: bool  # the lap was still running at the cap
    interventions: int  # instructor interventions during the lap (up to the cap)
    escape_fraction: float  # fraction of the lap's ticks in an escape sequence

    @property
    def ratio(self) -> float:
        """Lap time ÷ the optimal driver's (about the cap factor at most)."""
        return self.lap_time / self.optimal_time


class SeverityError(LadError):
    """A severity measurement or calibration that cannot be done as asked (the message says why and what to do)."""


def severity_courses() -> list[str]:
    """The built-in courses severity is measured on: the training and validation roles, in catalogue order."""
    from lad.world.catalogue import list_courses

    return [entry.name for entry in list_courses() if entry.role in SEVERITY_ROLES]


def training_courses() -> list[str]:
    """The built-in training courses (what :func:`calibrate` measures on by default)."""
    from lad.world.catalogue import list_courses

    return [entry.name for entry in list_courses(role="train")]


def check_courses(courses: Sequence[str]) -> list[str]:
    """``courses`` as a list, refusing an empty one and any built-in course whose role is not train or validation."""
    from lad.world.catalogue import list_courses

    roles = {entry.name: entry.role for entry in list_courses()}
    courses = list(courses)
    if not courses:
        raise InputError("severity", "courses", courses, f"at least one course, e.g. {', '.join(severity_courses())}")
    for name in courses:
        if roles.get(name) not in SEVERITY_ROLES:
            raise InputError("severity", "course", name,
                             f"a built-in training or validation course ({', '.join(severity_courses())}); "
                             "severity is never measured on the test course")
    return courses


def _track_laps(course_name: str, track: int, laps: int, seed: int, disability: Composite | None, cap: float,
                wheelchair: str) -> list[tuple[float, ...]]:
    """One run of ``laps`` wheelchairs side by side on one track (one worker's job).

    Without ``disability``: the optimal driver's lap time per chair (a 1-tuple each; nan past
    :data:`OPTIMAL_CAP`). With it: per chair ``(lap_time or nan, interventions, escape_fraction)`` within ``cap``.
    """
    from lad.sim.spec_yaml import get_spec
    from lad.world.catalogue import get_course

    course = get_course(course_name)
    goals = course.tracks[track]
    if disability is None:
        triad = Triad(course, get_spec(wheelchair), [Seat()] * laps,
                      TriadConfig(max_lap_time=OPTIMAL_CAP, record_scans=False))
        return [(float(time),) for time in triad.run_lap(goals, seed=seed).finish_time]
    triad = Triad(course, get_spec(wheelchair), [Seat(driver=disability.name)] * laps,
                  TriadConfig(max_lap_time=cap, record_scans=False), disabilities={disability.name: disability})
    trace = triad.run_lap(goals, seed=seed)
    return [(float(trace.finish_time[b]), interventions(trace, b), escape_fraction(trace, b)) for b in range(laps)]


def _tracks_of(courses: Sequence[str], tracks: Mapping[str, Sequence[int]] | None) -> list[tuple[str, int]]:
    from lad.world.catalogue import get_course

    pairs = []
    for name in courses:
        known = sorted(get_course(name).tracks)
        chosen = list((tracks or {}).get(name, known))
        for t in chosen:
            if t not in known:
                raise InputError(name, "track", t, f"one of the course's tracks {known}")
        pairs.extend((name, t) for t in chosen)
    return pairs


def _check_laps(laps: int, seed: int) -> None:
    if int(laps) != laps or laps < 1:
        raise ConfigError("severity", "laps", laps, "a positive number of laps per track")
    if int(seed) != seed or seed < 0:
        raise ConfigError("severity", "seed", seed, "an integer seed ≥ 0")


def optimal_lap_times(courses: Sequence[str], laps: int, seed: int = 0, *,
                      tracks: Mapping[str, Sequence[int]] | None = None, wheelchair: str = "arta",
                      workers: int | None = None, progress: Callable[[int, int], None] | None = None,
                      ) -> dict[tuple[str, int], np.ndarray]:
    """The optimal driver's lap times ``(laps,)`` [s] per ``(course, track)``: the severity ratio's denominators.

    Each track is one run of ``laps`` wheelchairs side by side with ``seed``, as :func:`measure_severity` drives
    the disabled laps.

    Args:
        courses: training or validation courses (:func:`check_courses`).
        laps: laps per track.
        seed: the runs' seed.
        tracks: per course the tracks to drive (default: all of them).
        wheelchair: the wheelchair spec's name.
        workers: processes (default: the CPU count; 1 drives in this process), one track at a time each.
        progress: called as ``progress(laps_done, laps_total)``.

    Raises:
        SeverityError: an optimal lap did not finish within :data:`OPTIMAL_CAP` (no ratio can be formed).
    """
    _check_laps(laps, seed)
    pairs = _tracks_of(check_courses(courses), tracks)
    jobs = [(name, t, int(laps), int(seed), None, OPTIMAL_CAP, wheelchair) for name, t in pairs]
    from lad.evaluate.campaign.engine.executors import map_in_processes  # the campaign's spawn pool

    results = map_in_processes(_track_laps, jobs, workers=workers or multiprocessing.cpu_count() or 1,
                               progress=progress, units=[laps] * len(jobs))
    times = {}
    for (name, t), rows in zip(pairs, results, strict=True):
        times[name, t] = np.array([row[0] for row in rows])
        if not np.all(np.isfinite(times[name, t])):
            raise SeverityError(f"the optimal driver did not finish {name} track {t} (seed {seed}, {laps} laps) "
                                f"within {OPTIMAL_CAP:g} s, so those laps have no severity ratio; try another seed")
    return times


def measure_severity(disability: Composite, courses: Sequence[str], laps: int, seed: int = 0, *,
                     tracks: Mapping[str, Sequence[int]] | None = None, cap_factor: float = CAP_FACTOR,
                     optimal_times: Mapping[tuple[str, int], np.ndarray] | None = None, wheelchair: str = "arta",
                     workers: int | None = None, progress: Callable[[int, int], None] | None = None,
                     ) -> list[SeverityLap]:
    """Unassisted laps of ``disability`` on every track of ``courses`` beside the optimal driver's.

    Each track is one run of ``laps`` wheelchairs side by side with ``seed`` (as ``lad drive --laps``); chair
    ``b``'s lap is compared with chair ``b``'s lap of the optimal driver's run with the same seed.

    Args:
        disability: the disability (e.g. ``get_disability("driver-1")`` or one of its ``scaled`` versions).
        courses: training or validation courses (:func:`check_courses`; never the test course).
        laps: laps per track.
        seed: the runs' seed.
        tracks: per course the tracks to drive (default: all of them).
        cap_factor: a lap still running at ``cap_factor`` × the track's mean optimal lap time is censored at that
            time (> 1).
        optimal_times: the optimal laps already driven (:func:`optimal_lap_times` with the same laps and seed),
            to drive only the disabled ones (calibration measures many scales against the same optimal laps);
            driven here when None.
        wheelchair: the wheelchair spec's name.
        workers: processes (default: the CPU count; 1 drives in this process), one track at a time each.
        progress: called as ``progress(laps_done, laps_total)``, the optimal laps (when driven here) counted first.

    Returns:
        One :class:`SeverityLap` per (course, track, chair), in that order.
    """
    if not (math.isfinite(cap_factor) and cap_factor > 1.0):
        raise ConfigError("measure_severity", "cap_factor", cap_factor, "a number of optimal lap times > 1")
    _check_laps(laps, seed)
    pairs = _tracks_of(check_courses(courses), tracks)
    workers = workers or multiprocessing.cpu_count() or 1
    offset = 0  # laps already driven, for the progress display: the optimal laps come first when driven here
    if optimal_times is None:
        offset = len(pairs) * laps
        optimal_times = optimal_lap_times(courses, laps, seed, tracks=tracks, wheelchair=wheelchair, workers=workers,
                                          progress=None if progress is None else
                                          (lambda done, total: progress(done, 2 * total)))
    for name, t in pairs:
        if len(optimal_times.get((name, t), ())) != laps:
            raise InputError("measure_severity", "optimal_times", (name, t), f"{laps} optimal lap times per track")
    caps = {pair: cap_factor * float(np.mean(optimal_times[pair])) for pair in pairs}
    jobs = [(name, t, int(laps), int(seed), disability, caps[name, t], wheelchair) for name, t in pairs]
    shown = None if progress is None else (lambda done, total: progress(offset + done, offset + total))
    from lad.evaluate.campaign.engine.executors import map_in_processes  # the campaign's spawn pool

    results = map_in_processes(_track_laps, jobs, workers=workers, progress=shown, units=[laps] * len(jobs))
    measured = []
    for (name, t), rows in zip(pairs, results, strict=True):
        cap = caps[name, t]
        for chair, (time, moved, escaping) in enumerate(rows):
            censored = not math.isfinite(time)
            measured.append(SeverityLap(name, t, int(seed), chair, float(optimal_times[name, t][chair]), cap,
                                        cap if censored else time, censored, int(moved), float(escaping)))
    return measured


def summarise_severity(laps: Sequence[SeverityLap]) -> list[dict]:
    """Per course (in the laps' order) and a last row ``"all"``: n laps, censored laps, and mean and sample std
    (ddof 1) of the ratio, the lap time [s], the optimal lap time [s], interventions per lap and escape fraction."""
    groups: dict[str, list[SeverityLap]] = {}
    for lap in laps:
        groups.setdefault(lap.course, []).append(lap)
    groups["all"] = list(laps)
    rows = []
    for course, group in groups.items():
        row = {"course": course, "n": len(group), "censored": sum(lap.censored for lap in group)}
        for key, values in (("ratio", [lap.ratio for lap in group]), ("lap_time", [lap.lap_time for lap in group]),
                            ("optimal_time", [lap.optimal_time for lap in group]),
                            ("interventions", [lap.interventions for lap in group]),
                            ("escape_fraction", [lap.escape_fraction for lap in group])):
            s = summarise(values)
            row[key] = {"mean": s.mean, "std": s.std}
        rows.append(row)
    return rows


def laps_as_dicts(laps: Sequence[SeverityLap]) -> list[dict]:
    """The laps as JSON-ready dicts, each with its ratio."""
    return [asdict(lap) | {"ratio": lap.ratio} for lap in laps]


def mean_ratio(laps: Sequence[SeverityLap]) -> float:
    """The mean severity ratio over ``laps`` (censored laps at the cap factor)."""
    return float(np.mean([lap.ratio for lap in laps]))
