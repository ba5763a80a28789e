"""``lad assistant``: what the remote assistant does — why its laps need the instructor, and how it compares."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

app = typer.Typer(help="The remote (imperfect) assistant: diagnose its interventions, compare it with none and "
                       "the simulated (perfect) assistant.\n\nExample: lad assistant compare --course test --laps 10",
                  no_args_is_help=True, add_completion=False)

_COURSE = typer.Option("test", help="A built-in course (lad world list) or a course YAML file.")
_TRACK = typer.Option(1, help="The course's track number.")
_WHEELCHAIR = typer.Option("arta", help="A wheelchair preset (lad wheelchair list) or a spec YAML file.")
_SEED = typer.Option(0, help="Seed of the run: the same seed gives the same laps.")
_MAX_LAP = typer.Option(900.0, help="Seconds after which a lap not finished counts as not finished.")
_COLUMNS = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())


def _course_and_track(course: str, track: int):
    from lad.core.errors import InputError
    from lad.world.catalogue import get_course

    the_course = get_course(course)
    if track not in the_course.tracks:
        raise InputError(the_course.name, "track", track, f"one of the course's tracks {sorted(the_course.tracks)}")
    return the_course, the_course.tracks[track]


@app.command()
def diagnose(course: str = _COURSE, track: int = _TRACK,
             driver: str = typer.Option("driver-1", help="A disability (lad disability list)."),
             laps: int = typer.Option(5, min=1, help="Laps, driven side by side in one batched run."),
             seed: int = _SEED, max_lap_time: float = _MAX_LAP, wheelchair: str = _WHEELCHAIR,
             out: Path = typer.Option(None, help="Write diagnosis.md and diagnosis.json into this directory."),
             as_json: bool = typer.Option(False, "--json", help="Print the counts and every intervention as JSON."),
             ) -> None:
    """Drive laps with the remote assistant (help always) and name the cause of every instructor intervention
    from the 10 s before it: wrong goal, stuck at a goal, linear/angular conflict, latency oscillation, ...

    Example: lad assistant diagnose --course test --track 1 --driver driver-1 --laps 5 --max-lap-time 900
    """
    from lad.agents.remote_assistant import remote_assistant_factory
    from lad.evaluate.assistant_diagnosis import diagnose_laps
    from lad.sim.spec_yaml import get_spec

    the_course, goals = _course_and_track(course, track)
    spec = get_spec(wheelchair)
    console = Console(stderr=as_json)
    with Progress(*_COLUMNS, console=console, transient=True) as bar:
        task = bar.add_task(f"{laps} lap(s) of track {track}: goals reached", total=laps * (len(goals) - 1))
        _, _, diagnosis = diagnose_laps(the_course, spec, driver, goals, laps=laps, seed=seed,
                                        max_lap_time=max_lap_time,
                                        make_remote=remote_assistant_factory(the_course, spec),
                                        progress=lambda done, total: bar.update(task, completed=done))
    record = {"course": the_course.name, "track": track, "driver": driver, "laps": laps, "seed": seed,
              "finished": diagnosis.finished, "counts": diagnosis.counts,
              "interventions": [vars(i) for i in diagnosis.interventions]}
    title = (f"{the_course.name}, track {track}, {driver}, remote assistant, help always: {laps} laps, "
             f"{diagnosis.finished} finished")
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "diagnosis.md").write_text(f"# {title}\n\n{diagnosis.table()}")
        (out / "diagnosis.json").write_text(json.dumps(record, indent=1))
    if as_json:
        print(json.dumps(record, indent=1))
        return
    console.print(title)
    console.print(diagnosis.table())


@app.command()
def compare(course: str = _COURSE, track: int = _TRACK,
            drivers: str = typer.Option("driver-1,driver-2,driver-3,driver-4,driver-5",
                                        help="Comma-separated disabilities (lad disability list)."),
            laps: int = typer.Option(10, min=2, help="Laps per (driver, assistant) cell."),
            seed: int = _SEED, max_lap_time: float = _MAX_LAP, wheelchair: str = _WHEELCHAIR,
            out: Path = typer.Option(Path("out/assistant-compare"), help="Directory for compare.md, compare.json "
                                                                        "and compare.png."),
            as_json: bool = typer.Option(False, "--json", help="Print every lap's values, the statistics and the "
                                                               "tests as JSON."),
            ) -> None:
    """The four metrics (lap time, path distance, escape fraction, interventions) with no, the remote and the
    simulated (perfect) assistant for each driver, help always: a table with 95 % intervals and n, one-sided
    Welch tests of the remote assistant against both, and one figure.

    Example: lad assistant compare --course test --track 1 --laps 10 --out out/assistant-compare
    """
    from lad.agents.disabilities import get_disability
    from lad.agents.remote_assistant import remote_assistant_factory
    from lad.evaluate.assistant_compare import (
        compare_assistants,
        comparison_record,
        comparison_table,
        save_comparison_png,
    )
    from lad.sim.spec_yaml import get_spec

    the_course, goals = _course_and_track(course, track)
    names = tuple(d.strip() for d in drivers.split(",") if d.strip())
    for name in names:
        get_disability(name)  # an unknown name fails here, in one line, before any lap is driven
    spec = get_spec(wheelchair)
    console = Console(stderr=as_json)
    total = len(names) * 3 * laps
    with Progress(*_COLUMNS, console=console, transient=True) as bar:
        task = bar.add_task(f"{total} laps of track {track}: goals reached", total=total * (len(goals) - 1))
        comparison = compare_assistants(the_course, spec, names, goals, laps=laps, seed=seed,
                                        max_lap_time=max_lap_time,
                                        make_remote=remote_assistant_factory(the_course, spec),
                                        progress=lambda done, _total: bar.update(task, completed=done))
    table = comparison_table(comparison)
    record = comparison_record(comparison)
    out.mkdir(parents=True, exist_ok=True)
    title = (f"{the_course.name}, track {track}, help always, {laps} laps per cell, seed {seed}, "
             f"cap {max_lap_time:g} s (mean ± 95 % half-width)")
    (out / "compare.md").write_text(f"# {title}\n\n{table}")
    (out / "compare.json").write_text(json.dumps(record, indent=1))
    figure = save_comparison_png(comparison, out / "compare.png")
    if as_json:
        print(json.dumps(record, indent=1))
        return
    console.print(title)
    console.print(table)
    console.print(f"wrote {out / 'compare.md'}, {out / 'compare.json'}, {figure}")
