"""``lad reproduce``: the thesis' chapter-5 experiments and the chapter-4 grid, one command, as a campaign."""

from __future__ import annotations

import sys
from pathlib import Path

import typer
from rich.console import Console

# profile -> built-in campaign spec (src/lad/evaluate/campaign/specs/reproduce-<profile>.yaml)
PROFILES = {"quick": "reproduce-quick", "full": "reproduce-full", "tiny": "reproduce-tiny"}


def reproduce_profile(profile: str, out: Path | None = None, *, executor: str = "local", workers: int | None = None,
                      ray_address: str | None = None, console: Console | None = None, results: Path | None = None,
                      command: str | None = None):
    """Run (or resume) the built-in spec of ``profile`` with progress bars, and write the results page
    ``results`` if given; returns its RunSummary.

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
    out = out or Path("out/reproduce") / profile
    summary = run_with_progress(spec, out, executor=executor, workers=workers, ray_address=ray_address,
                                console=console, command=command or f"lad reproduce --profile {profile} --out {out}")
    if results is not None:
        from lad.evaluate.campaign.engine.results import write_results
        from lad.evaluate.campaign.engine.runner import report_campaign

        _, sections = report_campaign(out)
        console.print(f"results page: {write_results(out, results, sections)}")
    return summary


def reproduce(
    profile: str = typer.Option("quick", help="quick (minutes: a small documented subset) | full (every experiment "
                                "at the sizes of docs/benchmarks.md) | tiny (seconds of driving; the test suite's)."),
    out: Path = typer.Option(None, help="Run directory (default out/reproduce/<profile>); reusing it resumes."),
    executor: str = typer.Option("local", help="local (a process pool) | ray"),
    workers: int = typer.Option(None, min=1, help="Processes (local) or CPUs of a local Ray (default: all cores)."),
    ray_address: str = typer.Option(None, help="A Ray cluster (auto, or ray://head:10001); without it "
                                    "--executor ray starts a local Ray."),
    dry_run: bool = typer.Option(False, "--dry-run", help="Print the profile's size (jobs, laps, driving, GLAD "
                                 "models and samples) and a time estimate; run nothing."),
    train_rate: float = typer.Option(None, min=1, help="With --dry-run: GLAD samples/s of one worker (default "
                                     "4,900, the JAX path per worker; `lad bench train` measures it)."),
    measure_caps: bool = typer.Option(False, "--measure-caps", help="With --dry-run: drive the optimal driver's "
                                      "reference laps first (seconds; cached in --out for the real run) so the "
                                      "lap caps in the estimate are exact."),
    results: Path = typer.Option(None, help="After the run, also write the results page here (e.g. "
                                 "docs/results.md), labelled with the profile, command, date and machine."),
) -> None:
    """Reproduce the thesis' experiments: figs. 5.7, 5.8, 5.10, tables 5.1–5.3 (perfect and remote
    demonstrators) and table 4.2, each beside the thesis' published values, in RUN/report.md and report.html.

    Examples:

      lad reproduce                      (the quick profile, a few minutes)

      lad reproduce --profile full --out out/reproduce/full

      lad reproduce --profile full --executor ray --ray-address auto --out /shared/reproduce

      lad reproduce --profile full --dry-run          (its size and a time estimate; nothing runs)

      lad reproduce --profile full --dry-run --measure-caps   (drives the optimal laps first: exact caps)

      lad reproduce --profile full --results docs/results.md

    Demonstrations, datasets, trainings and laps are cached jobs: an interrupted run resumes where it stopped
    (run the same command again); `lad campaign status RUN` shows how far it got.
    """
    if dry_run:
        from lad.apps.campaign_cli import print_size
        from lad.core.errors import InputError
        from lad.evaluate.campaign import load_spec

        if profile not in PROFILES:
            raise InputError("lad reproduce", "--profile", profile, " | ".join(PROFILES))
        print_size(load_spec(PROFILES[profile]), Console(width=max(Console().width, 150)), workers=workers,
                   train_rate=train_rate, out=out or Path("out/reproduce") / profile, measure_caps=measure_caps)
        return
    reproduce_profile(profile, out, executor=executor, workers=workers, ray_address=ray_address, results=results,
                      command=" ".join(["lad", "reproduce", *sys.argv[2:]]) if len(sys.argv) > 1 else None)
