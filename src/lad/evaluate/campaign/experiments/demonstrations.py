"""The ``demonstrations`` experiment: record demonstrations on several courses (one ``collect`` job per course,
in parallel) and build one LAD dataset from them (a ``build_dataset`` job) — the first two stages of the
thesis' pipeline (§4.2.1, §5.2), on which a ``train`` stage builds."""

from __future__ import annotations

from dataclasses import dataclass

from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.experiment import ExperimentContext, ExperimentKind, register_experiment_kind
from lad.evaluate.campaign.engine.job import Job
from lad.evaluate.campaign.engine.report import Section, Table, format_number
from lad.evaluate.campaign.experiments.stats import estimate


@dataclass(frozen=True, kw_only=True)
class DemonstrationOptions:
    """Settings of a ``demonstrations`` experiment: :class:`lad.data.recording.Campaign`'s fields per course,
    and the dataset's preprocessing and splits (default: the catalogue's roles)."""

    courses: tuple[str, ...] = ("train-corridor", "train-office", "train-apartment", "validation", "test")
    tracks: tuple[int, ...] = (1,)
    random_goals: int = 0
    sequences: int = 1
    drivers: tuple[str, ...] = ("driver-1",)
    assistants: tuple[str, ...] = ("simulated",)
    help_policy: str = "threshold"
    laps: int = 1
    max_lap_time: float = 600.0
    channels: int = 72
    window: int = 20
    train: tuple[str, ...] = ()
    validation: tuple[str, ...] = ()
    test: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.courses:
            raise ConfigError("demonstrations", "courses", self.courses, "at least one course")
        if isinstance(self.drivers, str | dict) or not all(isinstance(d, str) for d in self.drivers):
            raise ConfigError("demonstrations", "drivers", self.drivers, "a list of driver names or disability files "
                              "(a generated population is for assistive experiments)")


def collect_jobs(o: DemonstrationOptions, ctx: ExperimentContext) -> list[Job]:
    """One ``collect`` job per course."""
    return [Job("collect", {"courses": [course], "tracks": list(o.tracks), "random_goals": o.random_goals,
                            "sequences": o.sequences, "drivers": list(o.drivers), "assistants": list(o.assistants),
                            "help_policy": o.help_policy, "laps": o.laps, "max_lap_time": o.max_lap_time,
                            "wheelchair": ctx.wheelchair, "replicate": ctx.seed},
                label=f"{ctx.name}: collect on {course}") for course in o.courses]


def dataset_job(o: DemonstrationOptions, ctx: ExperimentContext) -> Job:
    """The ``build_dataset`` job over every course's ``collect`` job (what a ``train`` job depends on)."""
    deps = {f"collect-{job.params['courses'][0]}": job for job in collect_jobs(o, ctx)}
    params = {"channels": o.channels, "window": o.window, "train": list(o.train), "validation": list(o.validation),
              "test": list(o.test)}
    return Job("build_dataset", params, deps, label=f"{ctx.name}: build dataset")


def plan(o: DemonstrationOptions, ctx: ExperimentContext) -> list[Job]:
    """The dataset job (its collect jobs come along as dependencies)."""
    return [dataset_job(o, ctx)]


def report(o: DemonstrationOptions, ctx: ExperimentContext, jobs: list[Job]) -> Section:
    """Laps collected per course and driver, and the dataset's splits."""
    (dataset,) = jobs
    rows, records = [], []
    for _, job in sorted(dataset.deps.items()):
        laps = ctx.result(job).value["bags"]
        for driver in o.drivers:
            for assistant in o.assistants:
                mine = [lap for lap in laps if lap["driver"] == driver and lap["assistant"] == assistant]
                e = estimate([lap["finish_time"] for lap in mine])
                finished = sum(lap["finish_time"] is not None for lap in mine)
                rows.append([job.params["courses"][0], driver, assistant, f"{finished}/{len(mine)}",
                             f"{format_number(e.mean)} ({format_number(e.std, 2)})",
                             str(sum(lap["ticks"] for lap in mine))])
                records.append({"course": job.params["courses"][0], "driver": driver, "assistant": assistant,
                                "laps": len(mine), "finished": finished, "lap_time_mean": e.mean if e.n else None,
                                "lap_time_std": e.std if e.n else None, "ticks": sum(lap["ticks"] for lap in mine)})
    collected = Table(f"{ctx.name}-collected", "Demonstrations recorded (one bag per lap)",
                      ["course", "driver", "assistant", "finished laps", "lap time [s] mean (std)", "ticks"], rows,
                      f"n = {o.laps} lap(s) per course, goal sequence, driver and assistant; lap time over finished "
                      "laps.", records)
    splits = ctx.result(dataset).value["splits"]
    split_rows = [[split, ", ".join(s["courses"]) or "—", str(s["episodes"]), str(s["frames"])]
                  for split, s in splits.items()]
    split_records = [{"split": split, "courses": ",".join(s["courses"]), "episodes": s["episodes"],
                      "frames": s["frames"]} for split, s in splits.items()]
    dataset_table = Table(f"{ctx.name}-dataset", "LAD dataset: splits by physical course",
                          ["split", "courses", "episodes (laps)", "frames (10 Hz)"], split_rows,
                          f"{o.window}-frame windows, {o.channels} scan channels; statistics from the training split "
                          "only.", split_records)
    text = [f"Demonstrations by {', '.join(o.drivers)} with the {', '.join(o.assistants)} assistant on "
            f"{len(o.courses)} course(s); the dataset is in the build job's directory "
            f"(jobs/<key>/dataset, see `lad campaign status`)."]
    return Section(f"Demonstrations and dataset ({ctx.name})", text, [collected, dataset_table])


register_experiment_kind(ExperimentKind("demonstrations", DemonstrationOptions, plan, report,
                                        "collect demonstrations per course, then build one LAD dataset"))
