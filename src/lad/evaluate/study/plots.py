"""The study's bar chart: accuracy, fraction of time and IIHS per interface combination (matplotlib)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from lad.evaluate.study.scores import CombinationSummary  # noqa: E402


def save_summary_png(summary: Sequence[CombinationSummary], path: str | Path, *, title: str = "") -> Path:
    """Three panels of bars (accuracy, fraction of time, IIHS), one bar per combination with its 95 % interval."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = [s.combination for s in summary]
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.4), constrained_layout=True)
    x = np.arange(len(names))
    for ax, (label, attr) in zip(axes, (("accuracy", "accuracy"), ("fraction of time", "fraction_of_time"),
                                        ("IIHS", "iihs")), strict=True):
        stats = [getattr(s, attr) for s in summary]
        means = [st.mean for st in stats]
        errs = [st.ci95 if math.isfinite(st.ci95) else 0.0 for st in stats]
        ax.bar(x, means, yerr=errs, capsize=4, color=["#888888", "#4c72b0", "#dd8452", "#55a868"][:len(names)])
        ax.set_xticks(x, names)
        ax.set_ylim(0, 1)
        ax.set_title(label)
        ax.grid(axis="y", alpha=0.3)
    n = summary[0].n if summary else 0
    fig.suptitle(title or f"intention inference per interface combination (mean, 95 % CI, n = {n} trials each)",
                 fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def save_sweep_png(sweep: Sequence[tuple[float, Sequence[CombinationSummary]]], path: str | Path) -> Path:
    """Accuracy, fraction of time and IIHS against the take-over threshold, one line per combination."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    thresholds = [t for t, _ in sweep]
    names = [s.combination for s in sweep[0][1]] if sweep else []
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4), constrained_layout=True)
    for ax, (label, attr) in zip(axes, (("accuracy", "accuracy"), ("fraction of time", "fraction_of_time"),
                                        ("IIHS", "iihs")), strict=True):
        for k, name in enumerate(names):
            ax.plot(thresholds, [getattr(summary[k], attr).mean for _, summary in sweep], marker="o", ms=3,
                    label=name)
        ax.set_xlabel("take-over threshold (posterior of the best goal)")
        ax.set_title(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
