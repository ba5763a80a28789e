"""The generalisation experiments of thesis §5.4.2:

- ``validation_sets`` (fig. 5.7): one GLAD training on laps of one course and track, scored after every epoch on
  three validation sets of equal size — another lap of the same course and track, a lap of the same course on
  another track, a lap of another course — to show which of them reveals overfitting;
- ``training_courses`` (fig. 5.8): equal-size training sets from repeated laps of single courses against one
  combined from one lap of each course; the loss on the unseen test course over several training seeds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.experiment import ExperimentContext, ExperimentKind, register_experiment_kind
from lad.evaluate.campaign.engine.job import Job
from lad.evaluate.campaign.engine.report import Figure, Section, Table, format_number
from lad.evaluate.campaign.experiments.pipeline import collect_job, dataset_job, glad_job
from lad.evaluate.campaign.experiments.references import THESIS_FIG_5_7, THESIS_FIG_5_8
from lad.evaluate.campaign.experiments.stats import compare, estimate
from lad.evaluate.campaign.experiments.tables import interval_text

SAME_TRACK, OTHER_TRACK, OTHER_COURSE = "same course, same track", "same course, other track", "other course"


@dataclass(frozen=True, kw_only=True)
class ValidationSetsOptions:
    """Settings of a ``validation_sets`` experiment (fig. 5.7).

    Args:
        course, track: where the training laps are recorded; ``laps`` of them (side by side).
        other_track: the same course's other track (second validation set).
        other_course: a physically different course (third validation set; also the early-stopping split,
            though ``epochs`` run in full so that the curves show what happens after the minimum).
        driver, assistant, help_policy, max_lap_time: the demonstrations.
        epochs, learning_rate, max_train_samples: the one training.
    """

    course: str = "train-corridor"
    track: int = 1
    other_track: int = 2
    other_course: str = "validation"
    laps: int = 2
    driver: str = "driver-1"
    assistant: str = "simulated"
    help_policy: str = "threshold"
    max_lap_time: float = 300.0
    epochs: int = 30
    learning_rate: float = 1e-3
    max_train_samples: int = 0

    def __post_init__(self) -> None:
        if self.track == self.other_track or self.course == self.other_course:
            raise ConfigError("validation_sets", "other_track/other_course", (self.other_track, self.other_course),
                              "a track other than 'track' and a course other than 'course'")
        if self.epochs < 2 or self.laps < 1:
            raise ConfigError("validation_sets", "epochs/laps", (self.epochs, self.laps), "epochs >= 2, laps >= 1")


def _validation_training(o: ValidationSetsOptions, ctx: ExperimentContext) -> Job:
    def collect(course: str, track: int, laps: int, replicate: int) -> Job:
        return collect_job(ctx, course, driver=o.driver, assistant=o.assistant, track=track, laps=laps,
                           max_lap_time=o.max_lap_time, help_policy=o.help_policy, replicate=replicate)

    other_course = collect(o.other_course, o.track, 1, 0)
    data = dataset_job({"collect-train": collect(o.course, o.track, o.laps, 0), "collect-other": other_course},
                       train=[o.course], validation=[o.other_course], label=f"{ctx.name}: training dataset")
    same = dataset_job({"collect": collect(o.course, o.track, 1, 1)}, train=[o.course],
                       label=f"{ctx.name}: another lap of {o.course} track {o.track}")
    track = dataset_job({"collect": collect(o.course, o.other_track, 1, 1)}, train=[o.course],
                        label=f"{ctx.name}: a lap of {o.course} track {o.other_track}")
    monitors = {SAME_TRACK: ["same", "train"], OTHER_TRACK: ["track", "train"], OTHER_COURSE: ["dataset", "validation"]}
    return glad_job(data, replicate=0, epochs=o.epochs, patience=o.epochs, learning_rate=o.learning_rate,
                    max_train_samples=o.max_train_samples, extra={"monitors": monitors},
                    deps={"same": same, "track": track}, label=f"{ctx.name}: GLAD with three validation sets")


def plan_validation_sets(o: ValidationSetsOptions, ctx: ExperimentContext) -> list[Job]:
    """The one training job (its datasets and collect jobs come along)."""
    return [_validation_training(o, ctx)]


def _save_curves(history: list[dict], path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    epochs = [row["epoch"] for row in history]
    for name, colour in ((SAME_TRACK, "tab:blue"), (OTHER_TRACK, "tab:orange"), (OTHER_COURSE, "tab:green")):
        ax.plot(epochs, [row[f"monitor:{name}"] for row in history], marker=".", color=colour, label=name)
    ax.plot(epochs, [row["train"] for row in history], color="0.5", linestyle="--", label="training (running)")
    ax.set_xlabel("epoch")
    ax.set_ylabel("weighted MSE")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report_validation_sets(o: ValidationSetsOptions, ctx: ExperimentContext, jobs: list[Job]) -> Section:
    """The per-epoch losses of the three sets as a table and fig. 5.7."""
    value = ctx.result(jobs[0]).value
    history, sizes = value["history"], value["monitor_samples"]
    rows, records = [], []
    for name in (SAME_TRACK, OTHER_TRACK, OTHER_COURSE):
        losses = np.array([row[f"monitor:{name}"] for row in history], dtype=float)
        best = int(np.nanargmin(losses))
        # Overfitting shows as a loss that rises after its minimum: how far the last epoch ends above it.
        rise = float(losses[-1] / losses[best] - 1.0)
        rows.append([name, str(sizes[name]), format_number(losses[0]), format_number(losses[best]),
                     str(history[best]["epoch"]), format_number(losses[-1]), f"{100 * rise:.1f}%",
                     THESIS_FIG_5_7[name]])
        records.append({"validation_set": name, "samples": sizes[name], "first": losses[0], "minimum": losses[best],
                        "epoch_of_minimum": history[best]["epoch"], "last": losses[-1], "rise_after_minimum": rise})
    table = Table(f"{ctx.name}-summary", "Fig. 5.7: one GLAD training scored on three validation sets after every "
                  "epoch (weighted MSE)", ["validation set", "samples (n)", "epoch 1", "minimum", "at epoch",
                                           f"epoch {len(history)}", "last vs. minimum", "thesis fig. 5.7 (ref.)"],
                  rows, f"One training (n = 1 run: the figure is a single training, as in the thesis), "
                  f"{len(history)} epochs without early stopping, {value['train_samples']} training samples; the three "
                  "sets are cut to the same number of samples (evenly spaced). The last column says what the "
                  "reference thesis' figure shows (it publishes no numbers), not ours.", records)
    curves = Table(f"{ctx.name}-epochs", "Losses per epoch", list(history[0]), [], "one row per epoch",
                   history, shown=False)
    figure = ctx.figures / f"{ctx.name}-curves.png"
    _save_curves(history, figure, f"{o.course} track {o.track}: validation losses per epoch")
    rises = {r["validation_set"]: r["rise_after_minimum"] for r in records}
    text = [f"Training data: {o.laps} lap(s) of {o.course} track {o.track} by {o.driver} with the {o.assistant} "
            f"assistant; validation sets: another lap of that track, a lap of track {o.other_track}, a lap of "
            f"{o.other_course}.",
            f"Here the other-course loss ends {100 * rises[OTHER_COURSE]:.1f}% above its minimum, the same-track "
            f"loss {100 * rises[SAME_TRACK]:.1f}% and the other-track loss {100 * rises[OTHER_TRACK]:.1f}%."]
    return Section(f"Which validation set shows overfitting ({ctx.name})", text, [table, curves],
                   [Figure(figure, "Fig. 5.7: validation losses per epoch", "One training, three validation sets of "
                           f"{sizes[OTHER_COURSE]} samples each; log scale.")])


register_experiment_kind(ExperimentKind("validation_sets", ValidationSetsOptions, plan_validation_sets,
                                        report_validation_sets,
                                        "fig. 5.7: one GLAD training, three validation sets per epoch"))


@dataclass(frozen=True, kw_only=True)
class TrainingCoursesOptions:
    """Settings of a ``training_courses`` experiment (fig. 5.8).

    Args:
        courses: the training courses; each single-course set has ``len(courses)`` laps of its course, the
            combined set one lap of each; every set is then cut to the size of the smallest.
        track: the track driven while recording (every course).
        validation_course: early stopping; ``test_course``: the loss reported.
        driver, assistant, help_policy, max_lap_time: the demonstrations.
        seeds: trainings per set; ``epochs``, ``patience``, ``learning_rate``: each training.
    """

    courses: tuple[str, ...] = ("train-corridor", "train-office", "train-apartment")
    track: int = 1
    validation_course: str = "validation"
    test_course: str = "test"
    driver: str = "driver-1"
    assistant: str = "simulated"
    help_policy: str = "threshold"
    max_lap_time: float = 300.0
    seeds: int = 3
    epochs: int = 30
    patience: int = 5
    learning_rate: float = 1e-3

    def __post_init__(self) -> None:
        if len(self.courses) < 2:
            raise ConfigError("training_courses", "courses", self.courses, "at least two training courses")
        if self.seeds < 1:
            raise ConfigError("training_courses", "seeds", self.seeds, "a positive number of seeds")


COMBINED = "combined"


def _course_trainings(o: TrainingCoursesOptions, ctx: ExperimentContext) -> dict[str, list[Job]]:
    def collect(course: str, laps: int) -> Job:
        return collect_job(ctx, course, driver=o.driver, assistant=o.assistant, track=o.track, laps=laps,
                           max_lap_time=o.max_lap_time, help_policy=o.help_policy)

    held_out = {"collect-validation": collect(o.validation_course, 1), "collect-test": collect(o.test_course, 1)}
    repeated = {c: collect(c, len(o.courses)) for c in o.courses}
    splits = {"validation": [o.validation_course], "test": [o.test_course]}
    datasets = {c: dataset_job({"collect-train": repeated[c], **held_out}, train=[c], **splits,
                               label=f"{ctx.name}: {len(o.courses)} laps of {c}") for c in o.courses}
    datasets[COMBINED] = dataset_job({f"collect-{c}": repeated[c] for c in o.courses} | held_out,
                                     train=list(o.courses), **splits, max_laps=1,
                                     label=f"{ctx.name}: one lap of each course")
    equal = {f"equal-{name}": job for name, job in datasets.items()}
    return {name: [glad_job(data, replicate=s, epochs=o.epochs, patience=o.patience, learning_rate=o.learning_rate,
                            extra={"equal_to": sorted(equal)}, deps=equal,
                            label=f"{ctx.name}: GLAD on {name} (seed {s})")
                   for s in range(o.seeds)] for name, data in datasets.items()}


def plan_training_courses(o: TrainingCoursesOptions, ctx: ExperimentContext) -> list[Job]:
    """Every set's trainings."""
    return [job for jobs in _course_trainings(o, ctx).values() for job in jobs]


def _save_sets(values: dict[str, list[float]], path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for i, (name, ys) in enumerate(values.items()):
        ys = [y for y in ys if y is not None]
        colour = "tab:green" if name == COMBINED else "tab:blue"
        ax.scatter(np.full(len(ys), i) + np.linspace(-0.12, 0.12, len(ys)), ys, s=16, color=colour, zorder=3)
        e = estimate(ys)
        ax.errorbar([i + 0.3], [e.mean], yerr=[[e.mean - e.low], [e.high - e.mean]] if e.n > 1 else None, fmt="s",
                    color="k", capsize=4)
    ax.set_xticks(range(len(values)), list(values), rotation=15, fontsize=8)
    ax.set_ylabel("test MSE (help samples)")
    ax.grid(alpha=0.3)
    ax.set_title("Training sets of equal size: one dot per seed, mean and 95 % CI", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report_training_courses(o: TrainingCoursesOptions, ctx: ExperimentContext, jobs: list[Job]) -> Section:
    """Test loss per training set over seeds, Welch tests of combined against each single course, fig. 5.8."""
    trainings = _course_trainings(o, ctx)
    results = {name: [ctx.result(job).value for job in group] for name, group in trainings.items()}
    test = {name: [v["splits"]["test"]["model"]["help_mse"] for v in vs] for name, vs in results.items()}
    rows, records, seeds = [], [], []
    for name, vs in results.items():
        text, numbers = interval_text(test[name])
        if name == COMBINED:
            claim, p_text, p_value = "—", "—", None
        else:
            c = compare(test[name], test[COMBINED])
            p_value = c.p_value if c.p_value == c.p_value else None
            p_text = format_number(c.p_value, 2)
            claim = "combined lower" if c.significant() else "no significant difference"
        rows.append([name, str(len(vs)), str(vs[0]["train_samples"]), text,
                     format_number(estimate([v["splits"]["validation"]["model"]["weighted_mse"] for v in vs]).mean),
                     p_text, claim])
        records.append({"training_set": name, "seeds": len(vs), "train_samples": vs[0]["train_samples"],
                        **{f"test_mse_help_{k}": v for k, v in numbers.items() if k != "n"},
                        "welch_p_combined_lower": p_value})
        seeds += [{"training_set": name, "seed": v["seed"], "best_epoch": v["best_epoch"],
                   "test_mse_help": v["splits"]["test"]["model"]["help_mse"],
                   "validation_mse": v["splits"]["validation"]["model"]["weighted_mse"]} for v in vs]
    table = Table(f"{ctx.name}-summary", f"Fig. 5.8: test loss on {o.test_course} by training set (equal sizes)",
                  ["training set", "seeds (n)", "training samples", "test MSE mean ± std [95 % CI]",
                   "validation MSE (mean)", "p (Welch, combined lower)", "claim"], rows,
                  f"MSE on the test course's help samples; n = {o.seeds} training seed(s) per set; interval: "
                  "Student t, 95 %; one-sided Welch t-test that the combined set's mean is lower. Reference "
                  f"(thesis fig. 5.8, no numbers published): {THESIS_FIG_5_8}.", records)
    figure = ctx.figures / f"{ctx.name}-sets.png"
    _save_sets(test, figure)
    text = [f"Demonstrations by {o.driver} with the {o.assistant} assistant, track {o.track}, laps cut at "
            f"{o.max_lap_time:g} s: {len(o.courses)} laps of each of {', '.join(o.courses)}, or one lap of each "
            f"(combined); every set cut to {results[COMBINED][0]['train_samples']} samples; early stopping on "
            f"{o.validation_course}."]
    return Section(f"Single-course against combined training data ({ctx.name})", text,
                   [table, Table(f"{ctx.name}-seeds", "Every training", list(seeds[0]), [], "one row per training",
                                 seeds, shown=False)],
                   [Figure(figure, "Fig. 5.8: test loss by training set", f"n = {o.seeds} seed(s) per set.")])


register_experiment_kind(ExperimentKind("training_courses", TrainingCoursesOptions, plan_training_courses,
                                        report_training_courses,
                                        "fig. 5.8: equal-size single-course vs combined training sets, over seeds"))
