"""``lad campaign``: run evaluation campaigns from a spec, resume them, and see where they stand."""

from __future__ import annotations

import os
import sys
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
                      ray_address=ray_address, command=" ".join(["lad", "campaign", "run", *sys.argv[3:]]))


def run_with_progress(spec, out: Path, *, executor: str, workers: int | None, ray_address: str | None,
                      console: Console | None = None, command: str | None = None):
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
                what = ("compiling the closed loop's kernels, once for numba's cache" if p.event == "warming"
                        else f"{p.event}: {p.job.describe()[:50]}")
                bar.update(jobs, total=p.jobs_total, completed=p.jobs_done, description=f"jobs ({what})")
            bar.update(laps, total=p.units_total, completed=p.units_done)

        summary = run_campaign(spec, out, executor=executor, workers=workers, ray_address=ray_address,
                               on_progress=show, command=command)
    console.print(f"{summary.jobs} jobs: {summary.ran} run, {summary.cached} from the cache, "
                  f"in {summary.seconds:.1f} s on {executor}")
    stages = stage_times(out)
    if stages:
        console.print("time per stage (this attempt): " + "; ".join(
            f"{s.kind} {s.jobs} job(s) {s.seconds:.0f} s of work over {s.span:.0f} s" for s in stages))
    console.print(f"report: {summary.report_html}\n        {summary.report_md}")
    return summary


@app.command("status")
def status(directory: Path = typer.Argument(..., help="A campaign run directory.")) -> None:
    """Finished jobs per experiment and kind, attempts so far, and the report if there is one.

    Example: lad campaign status out/campaign/assistive
    """
    from lad.evaluate.campaign import campaign_status

    s = campaign_status(directory)
    console = Console()
    table = Table(title=f"campaign {s.name} in {directory} (code {s.code_version})", title_justify="left")
    for column in ("experiment", "kind", "finished", "total"):
        names = column in ("experiment", "kind")  # on a narrow terminal the names give way, not the figures
        table.add_column(escape(column), justify="left" if names else "right", no_wrap=not names)
    for experiment, kind, done, total in s.rows:
        table.add_row(experiment, kind, str(done), str(total))
    console.print(table)
    done, total = sum(r[2] for r in s.rows), sum(r[3] for r in s.rows)
    state = "complete" if done == total else f"{total - done} job(s) to run: `lad campaign run` the spec again"
    console.print(f"{s.attempts} attempt(s); {s.running_or_killed} job(s) running or killed mid-way; {state}")
    if s.report is not None:
        console.print(f"report: {s.report}")


@app.command("specs")
def specs() -> None:
    """The built-in campaign specs, the experiment kinds and the job kinds.

    Example: lad campaign specs
    """
    from lad.evaluate.campaign import builtin_specs, experiment_kinds, job_kinds
    from lad.evaluate.campaign.engine.spec import SPECS_DIR

    console = Console()
    console.print(f"built-in specs ({SPECS_DIR}): " + ", ".join(builtin_specs()))
    console.print("experiment kinds: " + "; ".join(f"{k.name} ({k.summary})" for k in experiment_kinds()))
    console.print("job kinds: " + "; ".join(f"{k.name} ({k.summary})" for k in job_kinds()))


def print_size(spec, console: Console, *, workers: int | None = None, train_rate: float | None = None,
               out: Path | None = None, measure_caps: bool = False) -> None:
    """Print the size of ``spec`` without running it: per experiment and job kind the jobs, laps, driving,
    GLAD models and their samples, and a rough time (:mod:`lad.evaluate.campaign.jobs.sizing`). With
    ``measure_caps``, first drive the optimal driver's reference laps (cached in ``out``, where the real run
    finds them) so that the lap caps are known."""
    from lad.evaluate.campaign import JobStore, code_version, make_executor, run_graph, topological
    from lad.evaluate.campaign.engine.runner import plan_campaign
    from lad.evaluate.campaign.jobs.sizing import Rates, campaign_size, reference_jobs, total_estimate

    rates = Rates(train=train_rate) if train_rate else Rates()
    version = code_version()
    planned = [(ctx.name, jobs) for ctx, _, jobs in plan_campaign(spec, out or Path("."), version)]
    references = reference_jobs(planned)
    if measure_caps and references:
        if out is None:
            raise typer.BadParameter("--measure-caps needs --out (the run directory that keeps the laps)")
        console.print(f"driving the {len(references)} reference job(s) of the lap caps into {out} ...")
        run_graph(topological(references, version), JobStore(out), make_executor("local", workers=workers),
                  version=version)
    sizes = campaign_size(planned, rates, out)
    if references:
        store = JobStore(out) if out is not None else None
        known = [r for r in references if store is not None and store.done(r.key_with(version))]
        laps = [max(lap["lap_time"] or float("inf") for lap in store.load(r.key_with(version)).value["laps"])
                for r in known] if store is not None else []
        console.print(f"lap caps: a multiple of the optimal driver's lap in {len(references)} reference job(s), "
                      + (f"{len(known)} of them driven already (longest optimal lap: "
                         + ", ".join(f"{t:.1f} s" for t in laps) + ")" if known else
                         "none driven yet: the bounds below use the reference's own cap × the factor "
                         "(--measure-caps --out RUN drives them first, in seconds)"))
    table = Table(title=f"campaign {spec.name}: size before running (upper bounds)", title_justify="left",
                  show_lines=False, pad_edge=False)
    for column in ("experiment", "kind", "jobs", "laps", "driving [min]", "GLAD models", "baseline fits",
                   "samples per model", "samples × epochs", "work [min]"):
        names = column in ("experiment", "kind")  # on a narrow terminal the names give way, not the figures
        table.add_column(escape(column), justify="left" if names else "right", no_wrap=not names)
    for s in sizes:
        table.add_row(s.experiment, s.kind, str(s.jobs), str(s.laps or ""), f"{s.driving / 60:,.0f}" if s.driving
                      else "", str(s.models or ""), str(s.fits or ""), f"{s.samples:,}" if s.samples else "",
                      f"{s.sample_epochs:,}" if s.sample_epochs else "", f"{s.estimate / 60:,.1f}")
    console.print(table)
    n = workers or os.cpu_count() or 1
    by_kind: dict[str, float] = {}
    for s in sizes:
        by_kind[s.kind] = by_kind.get(s.kind, 0.0) + s.estimate
    console.print(f"{sum(s.jobs for s in sizes)} jobs; work by kind: " + ", ".join(
        f"{kind} {seconds / 60:,.1f} min" for kind, seconds in by_kind.items()))
    console.print(f"estimate: about {total_estimate(sizes, n) / 60:,.0f} min on {n} worker(s), at {rates.drive:g} "
                  f"simulated s per s recording, {rates.evaluate:g} lap-s per s of assistive laps side by side, "
                  f"{rates.train:,.0f} GLAD samples/s (--train-rate), "
                  f"{rates.baseline_fit:g} s per baseline fit, per worker; upper bounds of laps (to the cap) and "
                  "epochs (no early stopping), so the run is usually shorter; numba compiling from cold adds about "
                  "a minute per worker.")


@app.command("plan")
def plan(
    spec: str = typer.Argument(..., help="A campaign spec YAML file, or a built-in spec's name (lad campaign specs)."),
    workers: int = typer.Option(None, min=1, help="Workers the estimate spreads the work over (default: cores)."),
    train_rate: float = typer.Option(None, min=1, help="GLAD samples/s of one worker for the estimate "
                                     "(default 1,800; `lad bench train` measures it)."),
    out: Path = typer.Option(None, help="A run directory of this spec: its finished jobs make lap caps exact."),
    measure_caps: bool = typer.Option(False, "--measure-caps", help="Drive the optimal driver's reference laps "
                                      "first (into --out; the real run reuses them) so the lap caps are exact."),
) -> None:
    """The size of a campaign before running it: jobs, laps, minutes of driving, GLAD models and samples per
    model, and a rough time estimate. Nothing runs.

    Examples:

      lad campaign plan reproduce-full

      lad campaign plan my-spec.yaml --workers 8 --train-rate 6000

      lad campaign plan reproduce-full --measure-caps --out out/reproduce/full
    """
    from lad.evaluate.campaign import load_spec

    print_size(load_spec(spec), Console(width=max(Console().width, 150)), workers=workers, train_rate=train_rate,
               out=out, measure_caps=measure_caps)


@app.command("report")
def report(
    directory: Path = typer.Argument(..., help="A finished campaign run directory."),
    results: Path = typer.Option(None, help="Also write the results page here (e.g. docs/results.md), its "
                                 "figures beside it in <stem>-figures/."),
) -> None:
    """Write a finished run's report again from its jobs (after a change to a report-only module), and
    optionally the project's results page with the command, date and machine of the run.

    Examples:

      lad campaign report out/reproduce/full --results docs/results.md

      lad campaign report out/campaign/assistive
    """
    from lad.evaluate.campaign.engine.results import write_results
    from lad.evaluate.campaign.engine.runner import report_campaign

    console = Console()
    paths, sections = report_campaign(directory)
    console.print(f"report: {paths['html']}\n        {paths['markdown']}")
    if results is not None:
        console.print(f"results page: {write_results(directory, results, sections)}")
