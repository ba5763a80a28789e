"""The size of a campaign before it runs (``lad reproduce --dry-run``, ``lad campaign plan``): per experiment and
job kind, how many jobs, how much driving, how many GLAD models on how many samples, how many laps, and a rough
time from throughput figures a user can give.

Every figure is an *upper bound* read from the jobs' parameters: a lap counts until its cap (a lap that
finishes sooner drives less, and a demonstration lap cut at its cap gives exactly that much), a GLAD model
counts every epoch (early stopping ends sooner). Where a cap is a multiple of the optimal driver's lap
(``lap_cap_factor``), the optimal driver's lap is known only once its job has run: the bound then uses that
job's own cap, unless the run directory already holds its result.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from lad.evaluate.campaign.engine.job import Job, code_version, topological
from lad.evaluate.campaign.engine.store import JobStore

SAMPLE_RATE = 10.0  # [Hz] recorded samples per second of driving (the triad's 0.1 s tick)


@dataclass(frozen=True)
class Rates:
    """Throughputs behind the time estimate, per worker (one process on one core).

    Attributes:
        drive: [simulated s / wall s] recording demonstrations (``collect``: one wheelchair, bags written); the
            default is a 610 s demonstration lap (driver-2 with the simulated assistant) on a training course,
            10-13 s of wall time on one core of the 2-core machine under load.
        evaluate: [lap-seconds / wall s] assistive laps (``evaluate``), which drive side by side (a job's laps
            are one batch): Σ over the batch's laps of their simulated time, per second. Measured on 2026-12-23
            with 10 laps of driver-1 on the test course's track 1 on one core (CPU time): about 600 unassisted,
            290 with a learned assistant (its network runs on every chair's 20-frame window each tick); the
            default takes the slower.
        train: [samples / s] GLAD training, one sample through one epoch (default: the JAX training path, the
            default learner, in a 10-seed sweep on two one-thread workers: 9,874 samples/s in aggregate on the
            quiet 2-core machine on 2026-12-24, about 4,900 per worker; give your learner's measured rate from
            `lad bench train`).
        baseline_fit: [s] one chapter-4 baseline fit (table 4.2): 154 fits took 914 s of job time in the
            full profile of 2026-12-14 (docs/benchmarks.md).
    """

    drive: float = 50.0
    evaluate: float = 250.0
    train: float = 4900.0
    baseline_fit: float = 6.0


@dataclass(frozen=True)
class StageSize:
    """One experiment's jobs of one kind.

    Attributes:
        experiment, kind: which.
        jobs: how many (jobs shared with an earlier experiment are counted there).
        laps: laps driven (``collect``, ``evaluate``).
        driving: [s] simulated driving, at most.
        models: GLAD models (``train``), and ``fits``: baseline fits.
        samples: the most training samples of one model.
        sample_epochs: Σ over GLAD models of samples × epochs, at most.
        estimate: [s] the jobs' summed work at the given :class:`Rates`.
    """

    experiment: str
    kind: str
    jobs: int
    laps: int = 0
    driving: float = 0.0
    models: int = 0
    fits: int = 0
    samples: int = 0
    sample_epochs: int = 0
    estimate: float = 0.0


def _collect_seconds(job: Job, max_laps: int = 0) -> float:
    p = job.params
    laps = job.units
    if max_laps:
        per_cell = int(p.get("laps", 1))
        laps = laps // per_cell * min(per_cell, max_laps)
    return laps * float(p.get("max_lap_time", 600.0))


def _train_samples(train: Job) -> int:
    """The most training samples of a ``train`` job: its dataset's training courses' driving at 10 Hz."""
    dataset = train.deps["dataset"]
    split = dataset.params.get("train") or []
    max_laps = int(dataset.params.get("max_laps", 0))
    seconds = sum(_collect_seconds(c, max_laps) for c in dataset.deps.values()
                  if c.kind == "collect" and (not split or set(c.params["courses"]) <= set(split)))
    # Corrections: at most every second of an overseen lap taken over (``oversee`` jobs that record).
    seconds += sum(_collect_seconds(c) for c in dataset.deps.values() if c.kind == "oversee")
    samples = int(seconds * SAMPLE_RATE)
    cap = int(train.params.get("max_train_samples", 0))
    return min(samples, cap) if cap else samples


def _evaluate_cap(job: Job, store: JobStore | None, version: str) -> float:
    p = job.params
    if "lap_cap_factor" not in p:
        return float(p.get("max_lap_time", 600.0))
    reference = job.deps["lap_cap"]
    if store is not None and store.done(reference.key_with(version)):
        from lad.evaluate.campaign.jobs.laps import lap_cap

        return lap_cap(store.load(reference.key_with(version)), float(p["lap_cap_factor"]))
    return float(p["lap_cap_factor"]) * float(reference.params.get("max_lap_time", 600.0))


def reference_jobs(planned: list[tuple[str, list[Job]]]) -> list[Job]:
    """The jobs whose laps set other jobs' caps (``lap_cap`` dependencies: the optimal driver's laps), once
    each: driving them first (they are short) makes :func:`campaign_size`'s caps exact."""
    version = code_version()
    found: dict[str, Job] = {}
    for _, jobs in planned:
        for _, job in topological(jobs, version):
            if "lap_cap" in job.deps:
                found.setdefault(job.deps["lap_cap"].key_with(version), job.deps["lap_cap"])
    return list(found.values())


def campaign_size(planned: list[tuple[str, list[Job]]], rates: Rates = Rates(), out: Path | None = None
                  ) -> list[StageSize]:
    """The size of each experiment's jobs by kind (see the module docstring).

    Args:
        planned: (experiment name, its jobs) in the spec's order, e.g. from
            :func:`lad.evaluate.campaign.engine.runner.plan_campaign`.
        rates: throughputs for the time estimate.
        out: a run directory whose finished jobs (the optimal driver's laps) make lap caps exact.
    """
    version = code_version()
    store = JobStore(out) if out is not None and (out / "jobs").is_dir() else None
    seen: set[str] = set()
    sizes = []
    for name, jobs in planned:
        cells: dict[str, dict] = {}
        for key, job in topological(jobs, version):
            if key in seen:
                continue
            seen.add(key)
            cell = cells.setdefault(job.kind, {"jobs": 0, "laps": 0, "driving": 0.0, "models": 0, "fits": 0,
                                               "samples": 0, "sample_epochs": 0, "estimate": 0.0})
            cell["jobs"] += 1
            if job.kind == "collect":
                seconds = _collect_seconds(job)
                cell["laps"] += job.units
                cell["driving"] += seconds
                cell["estimate"] += seconds / rates.drive
            elif job.kind == "oversee" and job.params.get("record"):  # bags written, like a collect
                seconds = job.units * float(job.params.get("max_lap_time", 600.0))
                cell["laps"] += job.units
                cell["driving"] += seconds
                cell["estimate"] += seconds / rates.drive
            elif job.kind in ("evaluate", "oversee"):
                seconds = job.units * _evaluate_cap(job, store, version)
                cell["laps"] += job.units
                cell["driving"] += seconds
                cell["estimate"] += seconds / rates.evaluate
            elif job.kind == "train":
                samples = _train_samples(job)
                cell["samples"] = max(cell["samples"], samples)
                if job.params.get("model", "glad") == "glad":
                    cell["models"] += 1
                    cell["sample_epochs"] += samples * job.units
                    cell["estimate"] += samples * job.units / rates.train
                else:
                    cell["fits"] += 1
                    cell["estimate"] += rates.baseline_fit
        sizes += [StageSize(name, kind, **cell) for kind, cell in cells.items()]
    return sizes


def total_estimate(sizes: list[StageSize], workers: int) -> float:
    """[s] wall time if the work spreads evenly over ``workers`` processes (a lower bound of the real one:
    dependencies make workers wait, numba compiles in each worker first)."""
    return sum(s.estimate for s in sizes) / max(1, workers)
