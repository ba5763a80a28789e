"""Running a campaign end to end: spec → jobs → executor → report, in a run directory::

    RUN/spec.yaml        the spec as given
    RUN/campaign.json    the plan: code version, every job's key, kind, label and experiment
    RUN/jobs/            finished jobs (see :mod:`.store`), RUN/events.jsonl what each attempt did
    RUN/results/         every table's data as parquet and CSV
    RUN/figures/         PNG plots
    RUN/report.md        the report; RUN/report.html the same, self-contained

Running again with the same spec and code takes every finished job from ``jobs/`` and runs only the rest.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from lad.evaluate.campaign.engine.executors import Progress, make_executor, run_graph
from lad.evaluate.campaign.engine.experiment import ExperimentContext
from lad.evaluate.campaign.engine.job import Job, code_version, topological
from lad.evaluate.campaign.engine.report import Section, write_report
from lad.evaluate.campaign.engine.spec import CampaignSpec
from lad.evaluate.campaign.engine.store import JobStore

PLAN = "campaign.json"


@dataclass(frozen=True)
class RunSummary:
    """What :func:`run_campaign` did."""

    out: Path
    report_md: Path
    report_html: Path
    jobs: int
    ran: int
    cached: int
    seconds: float


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def plan_campaign(spec: CampaignSpec, out: Path, version: str) -> list[tuple[ExperimentContext, Job, list[Job]]]:
    """Every experiment's context and jobs (results are looked up in ``out``'s store once they exist)."""
    store = JobStore(out)
    planned = []
    for experiment in spec.experiments:
        ctx = ExperimentContext(experiment.name, spec.seed, spec.wheelchair, out / "figures",
                                lambda job: store.load(job.key_with(version)))
        planned.append((ctx, experiment, experiment.kind.plan(experiment.options, ctx)))
    return planned


def machine() -> dict:
    """The machine a run ran on, for its report and results page: CPU model, cores, OS, Python."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "os": platform.platform(terse=True),
            "python": platform.python_version()}


def run_campaign(spec: CampaignSpec, out: str | Path, *, executor: str = "local", workers: int | None = None,
                 ray_address: str | None = None, on_progress: Callable[[Progress], None] | None = None,
                 command: str | None = None) -> RunSummary:
    """Run (or resume) ``spec`` in ``out`` on ``executor`` and write the report.

    Args:
        spec: the campaign (:func:`~.spec.load_spec`).
        out: the run directory (created; reusing one resumes it).
        executor: ``local`` (a process pool of ``workers``) or ``ray`` (``ray_address``, or a local Ray with
            ``workers`` CPUs).
        on_progress: called after every job event, and while jobs run as they report laps or epochs (a
            ``progress`` event; see :func:`~.executors.run_graph`): the CLI draws its progress bars from it.
        command: the command line that ran it, kept in ``campaign.json`` for the results page.

    Raises:
        JobFailed: a job failed (the finished ones are kept: run again after fixing the cause).
    """
    started = time.perf_counter()
    out = Path(out)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    version = code_version()
    planned = plan_campaign(spec, out, version)
    order = topological([job for _, _, jobs in planned for job in jobs], version)
    experiment_of = {}
    for ctx, _, jobs in planned:
        for key, _ in topological(jobs, version):
            experiment_of.setdefault(key, ctx.name)
    _atomic_write(out / "spec.yaml", spec.text)
    _atomic_write(out / PLAN, json.dumps({
        "name": spec.name, "source": spec.source, "code_version": version, "executor": executor,
        "workers": workers or os.cpu_count(), "command": command, "started": time.strftime("%Y-%m-%d %H:%M UTC",
                                                                                            time.gmtime()),
        "machine": machine(), "jobs": [{"key": key, "kind": job.kind, "label": job.describe(),
                                        "experiment": experiment_of[key], "units": job.units}
                                       for key, job in order]}, indent=1) + "\n")
    store = JobStore(out)
    before = store.finished_keys()
    run_graph(order, store, make_executor(executor, workers=workers, ray_address=ray_address), version=version,
              on_progress=on_progress)
    paths, _ = _write(spec, out, planned, version, len(order))
    cached = sum(1 for key, _ in order if key in before)
    return RunSummary(out, paths["markdown"], paths["html"], len(order), len(order) - cached, cached,
                      time.perf_counter() - started)


def _write(spec: CampaignSpec, out: Path, planned, version: str, jobs: int
           ) -> tuple[dict[str, Path], list[Section]]:
    sections: list[Section] = [experiment.kind.report(experiment.options, ctx, exp_jobs)
                               for ctx, experiment, exp_jobs in planned]
    preamble = [spec.description] if spec.description else []
    preamble.append(f"Code version {version}; campaign seed {spec.seed}; wheelchair {spec.wheelchair}; "
                    f"{jobs} jobs. Every number below is computed from this run directory's jobs/.")
    return write_report(out, f"Campaign {spec.name}", preamble, sections), sections


def report_campaign(out: str | Path) -> tuple[dict[str, Path], list[Section]]:
    """Write the report of a finished run directory again from its jobs (after a change of a report-only
    module: :mod:`.report`, the experiments, ...; their results stay valid); returns the report's paths and
    the sections.

    Raises:
        NotFoundError: ``out`` holds no campaign.
        InputError: some of its jobs are not finished under the current code (run the spec again).
    """
    from lad.core.errors import InputError, NotFoundError
    from lad.evaluate.campaign.engine.spec import parse_spec

    out = Path(out)
    if not (out / PLAN).is_file() or not (out / "spec.yaml").is_file():
        raise NotFoundError(f"{out}: no {PLAN} and spec.yaml here; is it a campaign run directory?")
    spec = parse_spec((out / "spec.yaml").read_text(encoding="utf-8"), str(out / "spec.yaml"))
    version = code_version()
    planned = plan_campaign(spec, out, version)
    order = topological([job for _, _, jobs in planned for job in jobs], version)
    missing = [job for key, job in order if not JobStore(out).done(key)]
    if missing:
        ran = json.loads((out / PLAN).read_text(encoding="utf-8"))["code_version"]
        raise InputError(str(out), "jobs", f"{len(missing)} of {len(order)} unfinished under code {version}",
                         f"a finished run: `lad campaign run {out / 'spec.yaml'} --out {out}` finishes it"
                         + (f" (it ran with code {ran})" if ran != version else ""))
    return _write(spec, out, planned, version, len(order))


@dataclass(frozen=True)
class StageTime:
    """One kind of job in the last attempt of a run: how many ran, their summed run time [s] (CPU-bound jobs:
    about their CPU time) and the span from the first start to the last finish [s] (wall clock)."""

    kind: str
    jobs: int
    seconds: float
    span: float


def stage_times(out: str | Path) -> list[StageTime]:
    """Per job kind, what the last attempt of the run directory ``out`` ran (cached jobs are not counted)."""
    out = Path(out)
    plan = json.loads((out / PLAN).read_text(encoding="utf-8"))
    kind_of = {job["key"]: job["kind"] for job in plan["jobs"]}
    events = JobStore(out).events()
    if not events:
        return []
    last = events[-1].get("attempt")
    started: dict[str, float] = {}
    rows: dict[str, list[float]] = {}
    for e in events:
        if e.get("attempt") != last or e["job"] not in kind_of:
            continue
        if e["event"] == "started":
            started[e["job"]] = e["time"]
        elif e["event"] == "done" and e["job"] in started:
            cell = rows.setdefault(kind_of[e["job"]], [0, 0.0, float("inf"), 0.0])
            cell[0] += 1
            cell[1] += e.get("seconds", 0.0)
            cell[2] = min(cell[2], started[e["job"]])
            cell[3] = max(cell[3], e["time"])
    return [StageTime(kind, int(n), round(seconds, 1), round(end - begin, 1))
            for kind, (n, seconds, begin, end) in sorted(rows.items(), key=lambda item: item[1][2])]


@dataclass(frozen=True)
class CampaignStatus:
    """What ``lad campaign status`` shows: per experiment and kind, finished jobs of the total."""

    name: str
    code_version: str
    rows: list[tuple[str, str, int, int]]  # (experiment, kind, done, total)
    attempts: int
    running_or_killed: int
    report: Path | None


def campaign_status(out: str | Path) -> CampaignStatus:
    """The state of the run directory ``out``.

    Raises:
        NotFoundError: ``out`` holds no campaign.
    """
    from lad.core.errors import NotFoundError

    out = Path(out)
    if not (out / PLAN).is_file():
        raise NotFoundError(f"{out}: no {PLAN} here; is it a campaign run directory (lad campaign run --out)?")
    plan = json.loads((out / PLAN).read_text(encoding="utf-8"))
    store = JobStore(out)
    finished = store.finished_keys()
    counts: dict[tuple[str, str], list[int]] = {}
    for job in plan["jobs"]:
        cell = counts.setdefault((job["experiment"], job["kind"]), [0, 0])
        cell[0] += job["key"] in finished
        cell[1] += 1
    events = store.events()
    stale = len([p for p in store.jobs.iterdir() if p.name.startswith(".tmp-")]) if store.jobs.is_dir() else 0
    return CampaignStatus(plan["name"], plan["code_version"], [(e, k, d, t) for (e, k), (d, t) in counts.items()],
                          len({e.get("attempt") for e in events}), stale,
                          out / "report.html" if (out / "report.html").is_file() else None)
