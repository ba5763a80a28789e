"""``lad record``: a demonstration campaign into a directory of bags with a manifest."""

from __future__ import annotations

import sys
from pathlib import Path

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn


def _names(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def record(
    *,
    out: Path = typer.Option(Path("out/record"), help="Directory for the bags and manifest.json."),
    courses: str = typer.Option("train-corridor,train-office,train-apartment,validation,test",
                                help="Comma-separated courses (lad world list) or course YAML files."),
    tracks: str = typer.Option("1", help="Comma-separated track ids driven on every course."),
    random_goals: int = typer.Option(0, help="Drive N random goals per lap instead of the tracks (thesis §4.2.1)."),
    sequences: int = typer.Option(1, help="Random goal sequences per course (with --random-goals)."),
    laps: int = typer.Option(1, min=1, help="Laps per course, goals, driver and assistant (side by side)."),
    drivers: str = typer.Option("driver-3", help="Comma-separated drivers: optimal, disabilities (lad disability "
                                                        "list) or disability files (NAME.yaml)."),
    assistants: str = typer.Option("simulated", help="Comma-separated assistants: none | simulated | remote."),
    help_policy: str = typer.Option("threshold", help="When the driver asks for help: always | never | threshold."),
    wheelchair: str = typer.Option("arta", help="A wheelchair preset or spec YAML."),
    seed: int = typer.Option(0, help="Campaign seed (each run's seed derives from it)."),
    max_lap_time: float = typer.Option(600.0, help="Seconds after which a lap is cut off."),
    resume: bool = typer.Option(True, help="When --out holds this campaign's manifest (an interrupted run), "
                                "record only the bags it does not list; --no-resume refuses an --out in use."),
) -> None:
    """Record demonstrations: courses × tracks (or random goals) × drivers × assistants × laps, one bag a lap.

    manifest.json is rewritten after every bag: after an interruption (Ctrl-C, a crash), run the same command
    again and it records only what is missing.

    Example: lad record --courses train-corridor,validation,test --tracks 1 --drivers driver-3 --laps 2
    --out out/record
    """
    from lad.data.recording import Campaign, plan_cells, run_campaign

    campaign = Campaign(courses=_names(courses), tracks=tuple(int(t) for t in _names(tracks)),
                        random_goals=random_goals, sequences=sequences, drivers=_names(drivers),
                        assistants=_names(assistants), help_policy=help_policy, laps=laps, wheelchair=wheelchair,
                        seed=seed, max_lap_time=max_lap_time)
    total = len(plan_cells(campaign))
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, transient=True) as bar:
        task = bar.add_task(f"recording {total * laps} lap(s)", total=total)
        manifest = run_campaign(campaign, out, progress=lambda done, _: bar.update(task, completed=done),
                                command=["lad", *sys.argv[1:]], resume=resume)
    print(f"manifest: {manifest}")
