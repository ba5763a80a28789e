"""The optimal driver on every track of the built-in courses over many seeds: which laps needed the instructor.

Issue 3 asks the optimal driver to finish every built-in track with no instructor intervention and no contact.
One lap per track (the slow requirement test) says little about a chaotic closed loop: a centimetre changes the
rest of a lap. :func:`sweep_driver` drives every track of the chosen courses once per seed, ARTA without a
disability or an assistant, spread over worker processes, and :func:`summarise` counts per track the laps that
needed the instructor, touched a wall or ran out of lap time (``lad bench driver``).

Example:
    >>> outcomes = sweep_driver(["test"], range(1), workers=1, config=TriadConfig(max_lap_time=5.0))
    >>> [(o.course, o.track, o.seed, o.finished) for o in outcomes]
    [('test', 1, 0, False), ('test', 2, 0, False)]
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from lad.agents.disabilities import get_disability
from lad.core.errors import ConfigError
from lad.triad.loop import OPTIMAL, Seat, Triad, TriadConfig


@dataclass(frozen=True)
class LapOutcome:
    """One lap of the optimal driver: where, with which seed, and what it needed."""

    course: str
    track: int
    seed: int
    lap_time: float  # [s] nan when the lap ran out of time
    interventions: int  # instructor interventions
    contact_ticks: int  # ticks in contact with a wall
    intervention_goals: tuple[int, ...]  # the goal ids being driven to when the instructor stepped in

    @property
    def finished(self) -> bool:
        """Reached the track's last goal within the lap time."""
        return math.isfinite(self.lap_time)

    @property
    def clean(self) -> bool:
        """Finished with no intervention and no contact: what issue 3 asks of every lap."""
        return self.finished and self.interventions == 0 and self.contact_ticks == 0


def _drive_track(course_name: str, track: int, seeds: tuple[int, ...], wheelchair: str,
                 config: TriadConfig | None, driver: str = "optimal") -> list[LapOutcome]:
    """Every seed's lap of one track (one worker's job: the Triad's plans are built once per track)."""
    from lad.sim.spec_yaml import get_spec
    from lad.world.catalogue import get_course

    course = get_course(course_name)
    triad = Triad(course, get_spec(wheelchair), [Seat(driver=driver)], config)
    outcomes = []
    for seed in seeds:
        trace = triad.run_lap(course.tracks[track], seed=seed)
        moved = np.flatnonzero(trace.intervention[:, 0])
        outcomes.append(LapOutcome(course_name, track, seed, float(trace.finish_time[0]), len(moved),
                                   int(np.count_nonzero(trace.contact[:, 0])),
                                   tuple(sorted({int(trace.goal[t, 0]) for t in moved}))))
    return outcomes


def sweep_driver(courses: Sequence[str], seeds: Iterable[int], *, wheelchair: str = "arta",
                 workers: int | None = None, config: TriadConfig | None = None, driver: str = "optimal",
                 progress: Callable[[int, int], None] | None = None) -> list[LapOutcome]:
    """One lap of every track of ``courses`` per seed, by the optimal driver (or ``driver``, with no
    assistant); the outcomes sorted by course (in the given order), track and seed.

    Args:
        courses: built-in course names (or course files).
        seeds: the laps' seeds (each lap of a track with its own seed).
        wheelchair: the wheelchair spec's name.
        workers: processes (default: the CPU count; 1 drives in this process). Each takes one track at a time.
        config: the interaction's configuration (default: :class:`TriadConfig`'s).
        driver: ``"optimal"``, a built-in disability's name or a disability file (``*.yaml``): the disabled
            driver drives alone, the instructor stepping in as for the optimal one.
        progress: called as ``progress(laps_done, laps_total)`` as each track's laps finish.
    """
    from lad.world.catalogue import get_course

    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ConfigError("sweep_driver", "seeds", seeds, "at least one seed")
    if driver != OPTIMAL:
        get_disability(driver)  # a bad name or file is refused here, not in a worker
    driver = str(driver)
    jobs = [(name, track) for name in courses for track in sorted(get_course(name).tracks)]
    from lad.evaluate.campaign.engine.executors import map_in_processes

    results = map_in_processes(_drive_track, [(name, track, seeds, wheelchair, config, driver) for name, track in jobs],
                               workers=workers or multiprocessing.cpu_count() or 1, progress=progress,
                               units=[len(seeds)] * len(jobs))
    return [outcome for track_outcomes in results for outcome in track_outcomes]


def summarise(outcomes: Sequence[LapOutcome]) -> list[dict]:
    """Per track (in the outcomes' order) and a last row for all of them: laps, laps not clean, interventions,
    contact ticks, laps over time, mean and max lap time of the finished laps [s], and the seeds not clean."""
    groups: dict[tuple[str, object], list[LapOutcome]] = {}
    for o in outcomes:
        groups.setdefault((o.course, o.track), []).append(o)
    groups[("all", "")] = list(outcomes)
    rows = []
    for (course, track), laps in groups.items():
        times = [o.lap_time for o in laps if o.finished]
        rows.append({"course": course, "track": track, "laps": len(laps),
                     "not_clean": sum(not o.clean for o in laps),
                     "interventions": sum(o.interventions for o in laps),
                     "contact_ticks": sum(o.contact_ticks for o in laps),
                     "over_time": sum(not o.finished for o in laps),
                     "mean_lap_time": float(np.mean(times)) if times else math.nan,
                     "max_lap_time": float(np.max(times)) if times else math.nan,
                     "seeds_not_clean": [o.seed for o in laps if not o.clean] if course != "all" else []})
    return rows


def outcomes_as_dicts(outcomes: Sequence[LapOutcome]) -> list[dict]:
    """The outcomes as JSON-ready dicts (a lap over time has ``lap_time`` None)."""
    return [asdict(o) | {"lap_time": o.lap_time if o.finished else None,
                         "intervention_goals": list(o.intervention_goals)} for o in outcomes]
