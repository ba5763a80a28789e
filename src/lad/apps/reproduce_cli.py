"""``lad reproduce``: the thesis' chapter-5 experiments and the chapter-4 grid, one command, as a campaign."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console

# profile -> built-in campaign spec (src/lad/evaluate/campaign/specs/reproduce-<profile>.yaml)
PROFILES = {"quick": "reproduce-quick", "full": "reproduce-full", "tiny": "reproduce-tiny"}


def reproduce_profile(profile: str, out: Path | None = None, *, executor: str = "local", workers: int | None = None,
                      ray_address: str | None = None, console: Console | None = None):
    """Run (or resume) the built-in spec of ``profile`` with progress bars; returns its RunSummary.

    Raises:
        InputError: an unknown profile.
    """
    from lad.apps.campaign_cli import run_with_progress
    from lad.core.errors import InputError
    from lad.evaluate.campaign import load_spec

    if profile not in PROFILES:
        raise InputError("lad reproduce", "--profile", profile, " | ".join(PROFILES))
    spec = load_spec(PROFILES[profile])
    console = console or Console()
    console.print(f"lad reproduce --profile {profile}: {spec.description}")
    return run_with_progress(spec, out or Path("out/reproduce") / profile, executor=executor, workers=workers,
                             ray_address=ray_address, console=console)


def reproduce(
    profile: str = typer.Option("quick", help="quick (minutes: a small documented subset) | full (every experiment "
                                "at the sizes of docs/benchmarks.md) | tiny (seconds of driving; the test suite's)."),
    out: Path = typer.Option(None, help="Run directory (default out/reproduce/<profile>); reusing it resumes."),
    executor: str = typer.Option("local", help="local (a process pool) | ray"),
    workers: int = typer.Option(None, min=1, help="Processes (local) or CPUs of a local Ray (default: all cores)."),
    ray_address: str = typer.Option(None, help="A Ray cluster (auto, or ray://head:10001); without it "
                                    "--executor ray starts a local Ray."),
) -> None:
    """Reproduce the thesis' experiments: figs. 5.7, 5.8, 5.10, tables 5.1–5.3 (perfect and remote
    demonstrators) and table 4.2, each beside the thesis' published values, in RUN/report.md and report.html.

    Examples:

      lad reproduce                      (the quick profile, a few minutes)

      lad reproduce --profile full --out out/reproduce/full

      lad reproduce --profile full --executor ray --ray-address auto --out /shared/reproduce

    Demonstrations, datasets, trainings and laps are cached jobs: an interrupted run resumes where it stopped
    (run the same command again); `lad campaign status RUN` shows how far it got.
    """
    reproduce_profile(profile, out, executor=executor, workers=workers, ray_address=ray_address)
