"""``lad corrections``: rounds of learning from corrections (the demonstrator takes over from the model; every
correction joins the data and the model is trained again), run as a campaign and followed round by round."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(
    name="corrections",
    help="Learning from corrections, round by round: round 0 is offline LAD; in round k the demonstrator "
         "watches round k-1's model assist and takes over when it is wrong, and the takeovers train round k.\n\n"
         "Example: lad corrections run corrections-tiny --out out/corrections-tiny --workers 2",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def corrections_only(spec):
    """``spec`` with its ``corrections`` experiments only (e.g. the full profile's two): the other experiments'
    jobs then run only where these need them (round 0's offline LAD). The name gains ``-corrections`` when
    experiments were left out, so a report of the part is never taken for the whole.

    Raises:
        ConfigError: the spec has no ``corrections`` experiment.
    """
    import yaml

    from lad.evaluate.campaign.engine.spec import parse_spec

    names = [e.name for e in _corrections_experiments(spec)]
    if len(names) == len(spec.experiments):
        return spec
    data = yaml.safe_load(spec.text)
    data["experiments"] = {name: data["experiments"][name] for name in names}
    data["name"] = f"{spec.name}-corrections"
    data["description"] = f"The corrections experiments ({', '.join(names)}) of {spec.name}."
    return parse_spec(yaml.safe_dump(data, sort_keys=False, allow_unicode=True), spec.source)


def reuse_jobs(spec, out: Path, sources: list[Path]) -> int:
    """Bring the finished jobs of other run directories that ``spec`` needs into ``out`` (hard links where the
    file system allows, else copies), e.g. round 0 from a run of the whole profile; returns how many. Keys hold
    the code version, so only jobs this code would compute the same way are found. Each job is linked into a
    temporary directory and renamed into place, so a job directory is complete or absent, as the store keeps it.

    Raises:
        NotFoundError: a source is not a run directory.
    """
    import os
    import shutil
    import uuid

    from lad.core.errors import NotFoundError
    from lad.evaluate.campaign import JobStore, code_version
    from lad.evaluate.campaign.engine.job import topological
    from lad.evaluate.campaign.engine.runner import plan_campaign

    def link_or_copy(source: str, target: str) -> None:
        try:
            os.link(source, target)
        except OSError:
            shutil.copy2(source, target)

    version = code_version()
    needed = {key for _, _, jobs in plan_campaign(spec, out, version) for key, _ in topological(jobs, version)}
    store = JobStore(out)
    store.jobs.mkdir(parents=True, exist_ok=True)
    brought = 0
    for source in sources:
        found = JobStore(source)
        if not found.jobs.is_dir():
            raise NotFoundError(f"{source}/jobs is missing: --reuse takes a run directory (lad campaign run, "
                                "lad reproduce or lad corrections run)")
        for key in sorted(needed & found.finished_keys()):
            if store.done(key):
                continue
            staging = store.jobs / f".tmp-{key}-reuse-{uuid.uuid4().hex[:8]}"
            shutil.copytree(found.path(key), staging, copy_function=link_or_copy)
            staging.rename(store.path(key))
            brought += 1
    return brought


def _corrections_experiments(spec) -> list:
    from lad.core.errors import ConfigError

    found = [e for e in spec.experiments if e.kind.name == "corrections"]
    if not found:
        raise ConfigError(spec.source, "experiments", [e.kind.name for e in spec.experiments],
                          "at least one experiment of kind 'corrections' (e.g. the built-in corrections-tiny)")
    return found


@app.command("run")
def run(
    spec: str = typer.Argument(..., help="A campaign spec with a 'corrections' experiment, or a built-in "
                               "spec's name (corrections-tiny)."),
    out: Path = typer.Option(None, help="Run directory (default out/corrections/<spec name>); reusing it resumes."),
    executor: str = typer.Option("local", help="local (a process pool) | ray"),
    workers: int = typer.Option(None, min=1, help="Processes (local) or CPUs of a local Ray (default: all cores)."),
    ray_address: str = typer.Option(None, help="A Ray cluster to run on (e.g. auto); without it --executor ray "
                                    "starts a local Ray."),
    reuse: list[Path] = typer.Option(None, help="A run directory whose finished jobs this run needs (e.g. round 0 "
                                     "of a `lad reproduce` run) are taken as they are; repeat for several."),
) -> None:
    """Run every round of a spec's corrections experiments (and only them), then the report.

    The spec's other experiments run only as far as the corrections need them (round 0 is a ``lad``
    experiment's offline LAD when their settings agree); with --reuse, the jobs another run directory has
    finished are taken from it.

    Round 0 drives with the one of its trained seeds that assists best in a short closed-loop run on the
    validation course, and a round keeps the previous round's model unless one of its retrained models assists
    better in the same laps. Finished jobs are cached, so finished rounds are kept. The report
    gives per round the model accepted and its validation scores, the predictive MSE, the four assistive metrics
    and the assistant's burden, and the model chosen by validation MSE beside the one chosen by a closed-loop run.

    Examples:

      lad corrections run corrections-tiny --workers 2

      lad corrections run my-rounds.yaml --out out/rounds --executor ray

      lad corrections run reproduce-full --out out/corrections/full --reuse out/reproduce/full

    Killed mid-way, the same command resumes where it stopped.
    """
    from lad.apps.campaign_cli import run_with_progress
    from lad.evaluate.campaign import load_spec

    the_spec = corrections_only(load_spec(spec))
    out = out or Path("out/corrections") / the_spec.name
    if reuse:
        Console().print(f"{reuse_jobs(the_spec, out, list(reuse))} finished job(s) taken from "
                        + ", ".join(map(str, reuse)))
    run_with_progress(the_spec, out, executor=executor, workers=workers, ray_address=ray_address,
                      command=" ".join(["lad", "corrections", "run", *sys.argv[3:]]))


@app.command("status")
def status(directory: Path = typer.Argument(..., help="A run directory of `lad corrections run`.")) -> None:
    """Where each round stands: jobs finished, corrections recorded, burden.

    Per experiment, driver and round: the jobs finished of those the round needs (under the current code),
    the seconds of corrections recorded, and the burden of watching that round's model on the test course.

    Example: lad corrections status out/corrections/corrections-tiny
    """
    from lad.evaluate.campaign import JobStore, code_version
    from lad.evaluate.campaign.engine.experiment import ExperimentContext
    from lad.evaluate.campaign.engine.job import topological
    from lad.evaluate.campaign.engine.spec import parse_spec
    from lad.evaluate.campaign.experiments.corrections_plan import round_jobs
    from lad.triad.overseer import burden as overseer_burden

    spec_file = directory / "spec.yaml"
    if not spec_file.is_file():
        from lad.core.errors import NotFoundError

        raise NotFoundError(f"{spec_file} is missing: {directory} is not a run directory of `lad corrections run`")
    spec = parse_spec(spec_file.read_text(encoding="utf-8"), str(spec_file))
    store, version = JobStore(directory), code_version()
    finished = store.finished_keys()
    console = Console()
    table = Table(title=f"corrections in {directory}", title_justify="left")
    for column in ("experiment", "driver", "round", "jobs finished", "corrections [s]", "burden (test course)"):
        table.add_column(column, justify="left" if column in ("experiment", "driver") else "right")
    for experiment in _corrections_experiments(spec):
        ctx = ExperimentContext(experiment.name, spec.seed, spec.wheelchair, directory / "figures",
                                lambda job: store.load(job.key_with(version)))
        for driver, k, jobs, recording, watched in round_jobs(experiment.options, ctx):
            keys = [key for key, _ in topological(jobs, version)]
            done = sum(key in finished for key in keys)
            seconds = [store.load(j.key_with(version)).value for j in recording if j.key_with(version) in finished]
            corrected = f"{sum(lap['takeover_s'] for v in seconds for lap in v['laps']):.1f}" if recording else "—"
            burden = "—"
            if watched.key_with(version) in finished:
                laps = store.load(watched.key_with(version)).value["laps"]
                fraction, per_minute = overseer_burden(sum(lap["driven_s"] for lap in laps),
                                                       sum(lap["takeover_s"] for lap in laps),
                                                       sum(lap["takeovers"] for lap in laps))
                burden = "—" if math.isnan(fraction) else f"{fraction:.1%} of the time, {per_minute:.2f}/min"
            table.add_row(experiment.name, driver, str(k), f"{done}/{len(keys)}", corrected, burden)
    console.print(table)
    console.print(f"code {version}; run `lad corrections run` with the spec again to finish what is missing")


@app.command("retrain")
def retrain(
    corrections: list[Path] = typer.Argument(..., help="Directories of corrections: bags with corrections.json "
                                             "(an oversee job's bags/, or a lab's own recording)."),
    base: list[Path] = typer.Option(..., help="Bags (or directories of bags) of the earlier demonstrations; "
                                    "repeat for several."),
    model: Path = typer.Option(..., help="The model being corrected: a GLAD run directory (lad train). Its "
                               "config trains the next one, warm-started from its weights."),
    out: Path = typer.Option(..., help="Where to write the next round: OUT/dataset and OUT/run."),
    train: str = typer.Option(None, help="Training courses, comma-separated (default: the catalogue's roles)."),
    validation: str = typer.Option(None, help="Validation course(s), comma-separated."),
    test: str = typer.Option(None, help="Test course(s), comma-separated."),
    scratch: bool = typer.Option(False, "--scratch", help="Train from scratch instead of from --model's weights."),
    seed: int = typer.Option(None, help="Seed of dropout and sample order (and of the weights with --scratch); "
                             "default: --model's."),
) -> None:
    """Build the next model from recorded corrections: the earlier demonstrations and every correction in one
    dataset, then GLAD trained on it with the corrected model's settings.

    Example: lad corrections retrain out/corrections/round-1 --base out/bags --model out/runs/glad --out out/round-1
    """
    import dataclasses

    from lad.apps.dataset_cli import find_bags
    from lad.data.bag_reader import read_demonstration
    from lad.data.corrections import correction_sources
    from lad.data.dataset import LadDataset, SplitRule, build_dataset
    from lad.learn.glad_config import GladConfig
    from lad.learn.inputs import load_training_data
    from lad.learn.run import from_plain, read_config
    from lad.learn.train import TrainConfig, train_glad

    def courses(text: str | None) -> tuple[str, ...]:
        return tuple(c.strip() for c in text.split(",") if c.strip()) if text else ()

    config = read_config(model / "config.yaml")
    corrected = [source for directory in corrections for source in correction_sources(directory)]
    sources = [lambda b=b: read_demonstration(b) for b in find_bags(list(base))] + corrected
    rule = SplitRule(train=courses(train) or None, validation=courses(validation), test=courses(test))
    dataset = build_dataset(sources, out / "dataset", splits=rule)
    rounds = {}
    for e in LadDataset(dataset).episodes:
        rounds[e["round"]] = rounds.get(e["round"], 0) + e["length"]
    glad = from_plain(GladConfig, config.get("glad"), str(model / "config.yaml"))
    settings = from_plain(TrainConfig, config.get("train"), str(model / "config.yaml"))
    if seed is not None:
        settings = dataclasses.replace(settings, seed=seed)
    result = train_glad(load_training_data(dataset), out / "run", model_config=glad, train_config=settings,
                        init_from=None if scratch else model, extra_config={"dataset": str(dataset)})
    console = Console()
    console.print("dataset: " + ", ".join(f"round {k}: {n} frames" for k, n in sorted(rounds.items())))
    console.print(f"next model: {out / 'run'} (best epoch {result.best_epoch}, validation MSE "
                  f"{result.best_validation:.4g}, {'from scratch' if scratch else f'warm-started from {model}'})")
