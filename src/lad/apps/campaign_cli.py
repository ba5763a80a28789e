"""``lad campaign``: run evaluation campaigns from a spec, resume them, and see where they stand."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

app = typer.Typer(
    name="campaign",
    help="Evaluation campaigns: experiments → cached jobs on local processes or Ray → report.\n\n"
         "Example: lad campaign run assistive --out out/assistive",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.command("run")
def run(
    spec: str = typer.Argument(..., help="A campaign spec YAML file, or a built-in spec's name (lad campaign specs)."),
    out: Path = typer.Option(None, help="Run directory (default out/campaign/<spec name>); reusing it resumes."),
    executor: str = typer.Option("local", help="local (a process pool) | ray"),
    workers: int = typer.Option(None, min=1, help="Processes (local) or CPUs of a local Ray (default: all cores)."),
    ray_address: str = typer.Option(None, help="A Ray cluster to run on (e.g. auto or ray://head:10001); "
                                    "without it --executor ray starts a local Ray."),
) -> None:
    """Run a campaign: every job not already finished in the run directory, then the report.

    Examples:

      lad campaign run assistive --out out/assistive

      lad campaign run my-spec.yaml --executor ray --ray-address auto --out /shared/runs/my-spec

      lad campaign run src/lad/evaluate/campaign/specs/tiny.yaml --workers 2

    An interrupted run (Ctrl-C, a kill, a lost node) resumes where it stopped: run the same command again.
    """
    from lad.evaluate.campaign import load_spec

    the_spec = load_spec(spec)
    run_with_progress(the_spec, out or Path("out/campaign") / the_spec.name, executor=executor, workers=workers,
                      ray_address=ray_address)


def run_with_progress(spec, out: Path, *, executor: str, workers: int | None, ray_address: str | None,
                      console: Console | None = None):
    """Run ``spec`` in ``out`` with progress bars for jobs and for laps and epochs (those of finished jobs and
    those that running jobs have reported so far); print the summary, the time per stage and where the report is.
    Returns the :class:`~lad.evaluate.campaign.RunSummary`."""
    from lad.evaluate.campaign import run_campaign, stage_times

    console = console or Console()
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=True) as bar:
        jobs = bar.add_task("jobs", total=None)
        laps = bar.add_task("laps and epochs", total=None)

        def show(p) -> None:
            if p.event != "progress":  # a running job's laps: only the second bar moves
                bar.update(jobs, total=p.jobs_total, completed=p.jobs_done,
                           description=f"jobs ({p.event}: {p.job.describe()[:50]})")
            bar.update(laps, total=p.units_total, completed=p.units_done)

        summary = run_campaign(spec, out, executor=executor, workers=workers, ray_address=ray_address,
                               on_progress=show)
    console.print(f"{summary.jobs} jobs: {summary.ran} run, {summary.cached} from the cache, "
                  f"in {summary.seconds:.1f} s on {executor}")
    stages = stage_times(out)
    if stages:
        console.print("time per stage (this session): " + "; ".join(
            f"{s.kind} {s.jobs} job(s) {s.seconds:.0f} s of work over {s.span:.0f} s" for s in stages))
    console.print(f"report: {summary.report_html}\n        {summary.report_md}")
    return summary


@app.command("status")
def status(directory: Path = typer.Argument(..., help="A campaign run directory.")) -> None:
    """Finished jobs per experiment and kind, sessions so far, and the report if there is one.

    Example: lad campaign status out/campaign/assistive
    """
    from lad.evaluate.campaign import campaign_status

    s = campaign_status(directory)
    console = Console()
    table = Table(title=f"campaign {s.name} in {directory} (code {s.code_version})", title_justify="left")
    for column in ("experiment", "kind", "finished", "total"):
        table.add_column(escape(column), justify="left" if column in ("experiment", "kind") else "right")
    for experiment, kind, done, total in s.rows:
        table.add_row(experiment, kind, str(done), str(total))
    console.print(table)
    done, total = sum(r[2] for r in s.rows), sum(r[3] for r in s.rows)
    state = "complete" if done == total else f"{total - done} job(s) to run: `lad campaign run` the spec again"
    console.print(f"{s.sessions} session(s); {s.running_or_killed} job(s) running or killed mid-way; {state}")
    if s.report is not None:
        console.print(f"report: {s.report}")


@app.command("specs")
def specs() -> None:
    """The built-in campaign specs, the experiment kinds and the job kinds.

    Example: lad campaign specs
    """
    from lad.evaluate.campaign import builtin_specs, experiment_kinds, job_kinds
    from lad.evaluate.campaign.spec import SPECS_DIR

    console = Console()
    console.print(f"built-in specs ({SPECS_DIR}): " + ", ".join(builtin_specs()))
    console.print("experiment kinds: " + "; ".join(f"{k.name} ({k.summary})" for k in experiment_kinds()))
    console.print("job kinds: " + "; ".join(f"{k.name} ({k.summary})" for k in job_kinds()))
