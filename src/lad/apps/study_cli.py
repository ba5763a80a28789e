"""``lad study``: the intention-inference study (thesis §3.4) — stimuli, simulated participants, the web page."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import Progress
from rich.table import Table

app = typer.Typer(help="The intention-inference study (IIHS): drives to numbered goals, played back to "
                       "participants under four interface combinations.\n\nExample: lad study simulate --out out/study",
                  no_args_is_help=True)

_COURSE = typer.Option("test", "--course", help="A built-in course (lad world list) or a course YAML file.")
_START = typer.Option(3, "--start", help="The start goal of every generated drive.")
_GOALS = typer.Option("1,2,4,5,6,7,8,9,10", "--goals", help="Comma-separated candidate goals (numbered for people).")
_DRIVES = typer.Option(2, "--drives", min=1, help="Generated drives per goal.")
_DRIVER = typer.Option("driver-4", "--driver", help="The driver (lad disability list, or a disability "
                                                      "file NAME.yaml); the default has a tremor.")
_SEED = typer.Option(0, "--seed", help="Seed of the drives and of the participants' orders and goals.")
_CACHE = typer.Option(Path("out/study/stimuli"), "--cache", help="Directory where generated drives are cached.")
_RECORDED = typer.Option(None, "--drive", help="A recorded drive (trace .npz or bag) to use instead of generating; "
                                               "repeat for several.")


@dataclass(frozen=True)
class Stimuli:
    """The course and the drives of a study."""

    course: object
    drives: list
    goals: tuple[int, ...]


def load_stimuli(course: str, start: int, goals: str, drives: int, driver: str, seed: int, cache: Path,
                 recorded: list[Path] | None, console: Console | None = None) -> Stimuli:
    """Recorded drives when given, else the generated (cached) drives; the candidate goals."""
    from lad.evaluate.study.stimuli import StimulusSpec, generate_drives, load_drive
    from lad.world.catalogue import get_course

    the_course = get_course(course)
    goal_ids = tuple(int(g) for g in goals.split(",") if g.strip())
    if recorded:
        found = [load_drive(p, the_course) for p in recorded]
        return Stimuli(the_course, found, tuple(sorted(set(goal_ids) | {d.goal for d in found})))
    spec = StimulusSpec(course=course, start=start, goals=goal_ids, repetitions=drives, driver=driver, seed=seed)
    console = console or Console()
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("drives", total=len(goal_ids) * drives)
        made = generate_drives(spec, cache, progress=lambda msg: progress.update(task, description=msg))
        progress.update(task, completed=len(made))
    return Stimuli(the_course, made, goal_ids)


@app.command()
def stimuli(course: str = _COURSE, start: int = _START, goals: str = _GOALS, drives: int = _DRIVES,
            driver: str = _DRIVER, seed: int = _SEED, cache: Path = _CACHE,
            recorded: list[Path] = _RECORDED) -> None:
    """Generate (or load) the study's drives and list them: goal, duration, ticks, instructor interventions.

    Example: lad study stimuli --course test --start 3 --goals 1,2,4,5,6,7,8,9,10 --drives 2
    """
    console = Console()
    found = load_stimuli(course, start, goals, drives, driver, seed, cache, recorded, console)
    table = Table(title=f"study drives on {found.course.name} (cache {cache})")
    for col in ("drive", "start", "goal", "duration [s]", "ticks", "interventions"):
        table.add_column(escape(col))
    for d in found.drives:
        table.add_row(d.name, str(d.start), str(d.goal), f"{d.duration:.1f}", str(d.n_ticks), str(d.interventions))
    console.print(table)


@app.command()
def simulate(*, out: Path = typer.Option(Path("out/study"), "--out", help="Directory for the CSVs, table and PNG."),
             participants: int = typer.Option(12, "--participants", min=1, help="Simulated participants (12 in "
                                                                                "the thesis)."),
             course: str = _COURSE, start: int = _START, goals: str = _GOALS, drives: int = _DRIVES,
             driver: str = _DRIVER, seed: int = _SEED, cache: Path = _CACHE, recorded: list[Path] = _RECORDED,
             threshold: float = typer.Option(0.8, help="Posterior of the best goal at which the participant "
                                                       "takes over."),
             gaze_reference: str = typer.Option("goal", help="Gaze compared with the bearing of the goal "
                                                             "('goal') or of the way to it ('path')."),
             wheelchair: str = typer.Option("arta", help="Wheelchair preset (the planner's footprint)."),
             participant: str = typer.Option("bayes", help="'bayes' (the study's participant) or 'remote' (the "
                                                           "remote assistant's goal inference: map and stick, no "
                                                           "gaze).")) -> None:
    """Run the study with simulated participants (Bayesian goal inference from the shown cues).

    Writes trials.csv (every trial), summary.csv and summary.md (per combination, analysed trials),
    every_drive.csv (each drive under each combination once) and summary.png.

    Example: lad study simulate --participants 12 --drives 2 --seed 0 --out out/study

    The remote assistant as participant: lad study simulate --participant remote --out out/study-remote
    """
    from lad.core.errors import InputError
    from lad.evaluate.study.participant import ParticipantConfig
    from lad.evaluate.study.plots import save_summary_png
    from lad.evaluate.study.protocol import COMBINATIONS
    from lad.evaluate.study.scores import summarise, summary_markdown, write_results_csv, write_summary
    from lad.evaluate.study.simulate import StudyContext, every_drive, simulate_study

    console = Console()
    config = ParticipantConfig(threshold=threshold, gaze_reference=gaze_reference)
    found = load_stimuli(course, start, goals, drives, driver, seed, cache, recorded, console)
    if participant not in ("bayes", "remote"):
        raise InputError("lad study simulate", "--participant", participant, "'bayes' or 'remote'")
    with console.status("cost-to-go fields of the goals"):
        context = StudyContext.build(found.course, found.drives, wheelchair, found.goals)
        answering = None
        if participant == "remote":
            from lad.evaluate.study.remote_participant import RemoteParticipant
            from lad.sim.spec_yaml import get_spec

            answering = RemoteParticipant(found.course, context.fields.goals, get_spec(wheelchair))
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("participants", total=participants)
        results = simulate_study(context, participants=participants, seed=seed, config=config,
                                 progress=lambda done, total: progress.update(task, completed=done),
                                 participant=answering)
    out.mkdir(parents=True, exist_ok=True)
    write_results_csv(results, out / "trials.csv")
    summary = summarise(results, list(COMBINATIONS))
    write_summary(summary, out / "summary.csv")
    all_drives = every_drive(context, config=config, participant=answering)
    write_results_csv(all_drives, out / "every_drive.csv")
    table = summary_markdown(summary)
    every = summary_markdown(summarise(all_drives, list(COMBINATIONS)))
    (out / "summary.md").write_text(
        f"# Simulated participants ({participant}, {participants}, seed {seed}, threshold {threshold}, gaze reference "
        f"{gaze_reference})\n\nAnalysed trials of the protocol:\n\n{table}\nEvery drive under every combination "
        f"once:\n\n{every}")
    save_summary_png(summary, out / "summary.png")
    console.print(f"[bold]{participants} simulated participants, {len(results)} trials "
                  f"({sum(r.analysed for r in results)} analysed)[/]")
    console.print(table)
    console.print("every drive under every combination once:")
    console.print(every)
    console.print(f"wrote {out / 'trials.csv'}, {out / 'summary.csv'}, {out / 'summary.md'}, "
                  f"{out / 'every_drive.csv'}, {out / 'summary.png'}")


@app.command()
def sweep(out: Path = typer.Option(Path("out/study/sweep"), "--out", help="Directory for sweep.csv, sweep.md, "
                                                                         "sweep.png."),
          thresholds: str = typer.Option("0.5,0.6,0.7,0.8,0.9,0.95,0.98,0.99", help="Comma-separated take-over "
                                                                                      "thresholds."),
          course: str = _COURSE, start: int = _START, goals: str = _GOALS, drives: int = _DRIVES,
          driver: str = _DRIVER, seed: int = _SEED, cache: Path = _CACHE, recorded: list[Path] = _RECORDED,
          gaze_reference: str = typer.Option("goal", help="'goal' or 'path' (see lad study simulate)."),
          wheelchair: str = typer.Option("arta", help="Wheelchair preset (the planner's footprint).")) -> None:
    """The simulated participant's speed/accuracy trade-off over take-over thresholds.

    Every drive under every combination once, at each threshold: sweep.csv, sweep.md, sweep.png.

    Example: lad study sweep --drives 5 --out out/study/sweep
    """
    import csv

    from lad.evaluate.study.participant import ParticipantConfig
    from lad.evaluate.study.plots import save_sweep_png
    from lad.evaluate.study.simulate import StudyContext, threshold_sweep

    console = Console()
    values = [float(t) for t in thresholds.split(",") if t.strip()]
    found = load_stimuli(course, start, goals, drives, driver, seed, cache, recorded, console)
    with console.status("cost-to-go fields and beliefs"):
        context = StudyContext.build(found.course, found.drives, wheelchair, found.goals)
        result = threshold_sweep(context, values, config=ParticipantConfig(gaze_reference=gaze_reference))
    out.mkdir(parents=True, exist_ok=True)
    names = [s.combination for s in result[0][1]]
    lines = ["| threshold | " + " | ".join(f"{n} IIHS (acc., frac.)" for n in names) + " |",
             "|---|" + "---|" * len(names)]
    with (out / "sweep.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["threshold", "combination", "accuracy", "fraction_of_time", "iihs", "iihs_ci95", "n"])
        for t, summary in result:
            cells = []
            for s in summary:
                writer.writerow([t, s.combination, round(s.accuracy.mean, 6), round(s.fraction_of_time.mean, 6),
                                 round(s.iihs.mean, 6), round(s.iihs.ci95, 6), s.n])
                cells.append(f"{s.iihs.mean:.3f} ({s.accuracy.mean:.2f}, {s.fraction_of_time.mean:.2f})")
            lines.append(f"| {t:g} | " + " | ".join(cells) + " |")
    table = "\n".join(lines) + "\n"
    (out / "sweep.md").write_text(f"# Take-over threshold sweep ({len(found.drives)} drives, gaze reference "
                                  f"{gaze_reference})\n\n{table}")
    save_sweep_png(result, out / "sweep.png")
    console.print(table)
    console.print(f"wrote {out / 'sweep.csv'}, {out / 'sweep.md'}, {out / 'sweep.png'}")


@app.command()
def serve(host: str = typer.Option("127.0.0.1", help="Address to bind (loopback by default)."),
          port: int = typer.Option(8010, help="TCP port."),
          allow_host: list[str] = typer.Option([], help="Another name the page may be opened under (repeat); the "
                                               "loopback names and --host are always allowed."),
          out: Path = typer.Option(Path("out/study/web"), "--out", help="Directory for the participants' CSVs "
                                                                          "and the summary."),
          course: str = _COURSE, start: int = _START, goals: str = _GOALS, drives: int = _DRIVES,
          driver: str = _DRIVER, seed: int = _SEED, cache: Path = _CACHE, recorded: list[Path] = _RECORDED) -> None:
    """Serve the study's web page: a participant opens the printed URL (with its token) and answers the trials.

    Example: lad study serve --port 8010 --out out/study/web
    """
    import secrets

    import uvicorn
    from fastapi import FastAPI

    from lad.apps.web.security import AllowedHosts, HostGuard, is_loopback
    from lad.apps.web.study import StudyServer, mount_study

    console = Console()
    found = load_stimuli(course, start, goals, drives, driver, seed, cache, recorded, console)
    token = secrets.token_urlsafe(16)
    web = FastAPI(title="lad study", docs_url=None, redoc_url=None, openapi_url=None)
    hosts = AllowedHosts.for_listening(host, allow_host)
    web.add_middleware(HostGuard, hosts=hosts)
    mount_study(web, token=token, out_dir=out,
                server=StudyServer.build(found.course, found.drives, goals=found.goals, out_dir=out, seed=seed))
    if not is_loopback(host):
        console.print(f"[yellow]warning: binding {escape(host)} lets other machines reach the study page (it may be "
                      f"opened as {escape(hosts.describe())})[/]")
    console.print(f"study page: http://{host}:{port}/study?token={token}")
    uvicorn.run(web, host=host, port=port, log_level="warning")
