"""Scores of the intention-inference study (thesis §3.4.2, eq. 3.1).

Per trial: *accuracy* is 1 when the picked goal is the driver's goal, else 0; the *fraction of time* is the
moment of the take-over divided by the time the driver took to reach the goal (clipped to [0, 1]); and

    IIHS = accuracy * (1 - fraction of time)

so a wrong guess scores 0 however early it came, a right guess scores more the earlier it came, and a right
guess once the driver is at the goal scores 0. Per combination the scores are averaged over the analysed
trials (the recurring goals; with three of them per participant, the mean accuracy is the thesis' "goals
correctly inferred divided by three").
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from lad.core.errors import InputError


def iihs(correct: bool, fraction_of_time: float) -> float:
    """Inference of Intention Helpfulness Score of one trial, in [0, 1]."""
    frac = min(max(float(fraction_of_time), 0.0), 1.0)
    return float(bool(correct)) * (1.0 - frac)


@dataclass(frozen=True, kw_only=True)
class TrialResult:
    """One answered trial: a row of the results CSV."""

    participant: str
    trial: int  # position in the participant, from 0
    combination: str
    drive: str
    goal: int  # the driver's goal
    picked: int  # the participant's answer
    takeover_time: float  # [s] since the start of the drive
    duration: float  # [s] the drive's time to the goal
    analysed: bool

    @property
    def correct(self) -> bool:
        """The picked goal is the driver's goal."""
        return self.picked == self.goal

    @property
    def fraction_of_time(self) -> float:
        """Take-over time over the drive's duration, in [0, 1]."""
        return min(max(self.takeover_time / self.duration, 0.0), 1.0)

    @property
    def iihs(self) -> float:
        """The trial's IIHS."""
        return iihs(self.correct, self.fraction_of_time)

    def row(self) -> dict[str, object]:
        """The CSV row: the fields plus accuracy, fraction of time and IIHS."""
        # Times to the millisecond: a drive's duration is a sum of ticks (34.30000000000022), not a measurement.
        return {**asdict(self), "takeover_time": round(self.takeover_time, 3), "duration": round(self.duration, 3),
                "accuracy": int(self.correct), "fraction_of_time": round(self.fraction_of_time, 6),
                "iihs": round(self.iihs, 6)}


CSV_COLUMNS = [f.name for f in fields(TrialResult)] + ["accuracy", "fraction_of_time", "iihs"]


def replace_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` whole or not at all: into ``path.tmp``, flushed to disk, then renamed over
    ``path``. A full disk or a crash leaves the old file as it was (and raises :class:`OSError`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    try:
        with temporary.open("w", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path


def write_results_csv(results: Iterable[TrialResult], path: str | Path) -> Path:
    """All trials as a CSV with a header (:data:`CSV_COLUMNS`), replacing ``path`` whole (:func:`replace_text`)."""
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=CSV_COLUMNS)
    writer.writeheader()
    for r in results:
        writer.writerow(r.row())
    return replace_text(path, text.getvalue())


def read_results_csv(path: str | Path) -> list[TrialResult]:
    """Trials of a CSV written by :func:`write_results_csv` (derived columns are recomputed, not read)."""
    path = Path(path)
    out = []
    with path.open(newline="") as f:
        for i, row in enumerate(csv.DictReader(f), start=2):
            try:
                out.append(TrialResult(participant=row["participant"], trial=int(row["trial"]),
                                       combination=row["combination"], drive=row["drive"], goal=int(row["goal"]),
                                       picked=int(row["picked"]), takeover_time=float(row["takeover_time"]),
                                       duration=float(row["duration"]), analysed=row["analysed"] == "True"))
            except (KeyError, ValueError) as error:
                raise InputError(str(path), f"line {i}", str(error), f"a row with the columns {CSV_COLUMNS}") from None
    return out


@dataclass(frozen=True)
class Stat:
    """Mean, standard deviation (ddof 1) and the half-width of a 95 % t-interval of the mean over ``n`` values."""

    mean: float
    std: float
    ci95: float
    n: int

    @classmethod
    def of(cls, values: Sequence[float]) -> Stat:
        """The statistics of ``values`` (nan when empty; std and interval nan for one value)."""
        v = np.asarray(values, dtype=np.float64)
        n = len(v)
        if n == 0:
            return cls(math.nan, math.nan, math.nan, 0)
        if n == 1:
            return cls(float(v[0]), math.nan, math.nan, 1)
        from scipy.stats import t

        std = float(v.std(ddof=1))
        return cls(float(v.mean()), std, float(t.ppf(0.975, n - 1) * std / math.sqrt(n)), n)

    def text(self, digits: int = 3) -> str:
        """``mean (std)`` as the thesis' table 3.1 writes it."""
        return f"{self.mean:.{digits}f} ({self.std:.2f})" if self.n > 1 else f"{self.mean:.{digits}f}"


@dataclass(frozen=True)
class CombinationSummary:
    """The scores of one combination over the analysed trials."""

    combination: str
    accuracy: Stat
    fraction_of_time: Stat
    iihs: Stat

    @property
    def n(self) -> int:
        """Analysed trials."""
        return self.iihs.n


def summarise(results: Iterable[TrialResult], combinations: Sequence[str] | None = None,
              *, analysed_only: bool = True) -> list[CombinationSummary]:
    """Per combination (in the order given, else as first met): accuracy, fraction of time and IIHS over trials."""
    rows = [r for r in results if r.analysed or not analysed_only]
    names = list(combinations) if combinations is not None else list(dict.fromkeys(r.combination for r in rows))
    out = []
    for name in names:
        mine = [r for r in rows if r.combination == name]
        out.append(CombinationSummary(name, Stat.of([float(r.correct) for r in mine]),
                                      Stat.of([r.fraction_of_time for r in mine]), Stat.of([r.iihs for r in mine])))
    return out


def summary_markdown(summary: Sequence[CombinationSummary]) -> str:
    """A Markdown table like the thesis' table 3.1: mean (std) and the 95 % interval of the IIHS, with n."""
    lines = ["| combination | accuracy | frac. time | IIHS | IIHS 95 % CI | n |", "|---|---|---|---|---|---|"]
    for s in summary:
        ci = (f"[{s.iihs.mean - s.iihs.ci95:.3f}, {s.iihs.mean + s.iihs.ci95:.3f}]"
              if math.isfinite(s.iihs.ci95) else "—")
        lines.append(f"| {s.combination} | {s.accuracy.text()} | {s.fraction_of_time.text()} | {s.iihs.text()} | "
                     f"{ci} | {s.n} |")
    return "\n".join(lines) + "\n"


def participants_markdown(results: Iterable[TrialResult], combinations: Sequence[str]) -> str:
    """Mean IIHS of each participant under each combination (analysed trials), as the thesis' fig. 3.13 plots it;
    ``—`` where a participant has no analysed trial under a combination yet."""
    rows = [r for r in results if r.analysed]
    people = list(dict.fromkeys(r.participant for r in rows))
    lines = ["| participant | " + " | ".join(combinations) + " | best |", "|---|" + "---|" * (len(combinations) + 1)]
    for person in people:
        means = {}
        for c in combinations:
            scores = [r.iihs for r in rows if r.participant == person and r.combination == c]
            means[c] = float(np.mean(scores)) if scores else math.nan
        finite = {c: m for c, m in means.items() if math.isfinite(m)}
        best = max(finite, key=finite.get) if finite else "—"
        cells = [f"{means[c]:.3f}" if math.isfinite(means[c]) else "—" for c in combinations]
        lines.append(f"| {person} | " + " | ".join(cells) + f" | {best} |")
    return "\n".join(lines) + "\n"


def write_summary(summary: Sequence[CombinationSummary], path: str | Path) -> Path:
    """The summary as a CSV, one row per combination (mean, std, ci95 of each score, and n)."""
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    header = ["combination"]
    for score in ("accuracy", "fraction_of_time", "iihs"):
        header += [f"{score}_mean", f"{score}_std", f"{score}_ci95"]
    writer.writerow([*header, "n"])
    for s in summary:
        row: list[object] = [s.combination]
        for stat in (s.accuracy, s.fraction_of_time, s.iihs):
            row += [round(stat.mean, 6), round(stat.std, 6), round(stat.ci95, 6)]
        writer.writerow([*row, s.n])
    return replace_text(path, text.getvalue())
