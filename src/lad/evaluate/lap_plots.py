"""Pictures of laps: the course, the planned paths, the driven path coloured by who steered, and markers where
escape sequences ran and the instructor stepped in (matplotlib)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from lad.control.arbitration import Steering  # noqa: E402
from lad.evaluate.plots import draw_course  # noqa: E402
from lad.triad.trace import Trace  # noqa: E402
from lad.world.course import Course  # noqa: E402

STEERING_COLOURS = {Steering.DRIVER: "#1f77b4", Steering.ASSISTANT: "#ff7f0e", Steering.BLENDED: "#9467bd"}
STEERING_NAMES = {Steering.DRIVER: "driver steers", Steering.ASSISTANT: "assistant steers",
                  Steering.BLENDED: "blended"}


def draw_lap(course: Course, trace: Trace, b: int = 0, ax=None, *, title: str | None = None):
    """Draw wheelchair ``b``'s lap of ``trace`` on ``course`` into ``ax`` (a new figure when None)."""
    ax = draw_course(course, ax, tracks=False, labels=False, title=False)
    active = trace.lap_ticks(b)
    xy = trace.pose[active, b, :2]
    for plan in trace.plans:
        if plan.wheelchair == b:
            ax.plot(plan.path[:, 0], plan.path[:, 1], color="#2ca02c", lw=0.8, alpha=0.35, zorder=3)
    if len(xy) > 1:
        steering = trace.steering[active, b]
        segments = np.stack([xy[:-1], xy[1:]], axis=1)
        colours = [STEERING_COLOURS[int(s)] for s in steering[:-1]]
        ax.add_collection(LineCollection(segments, colors=colours, linewidths=2.0, zorder=4))
    escape = trace.escape[active, b]
    if escape.any():
        ax.scatter(*xy[escape].T, s=10, marker="x", color="#d62728", zorder=5, linewidths=0.8)
    moved = trace.intervention[:, b]
    if moved.any():
        ax.scatter(*trace.pose[moved, b, :2].T, s=120, marker="*", color="#000000", zorder=6)
    handles = [Line2D([], [], color=c, lw=2, label=STEERING_NAMES[k]) for k, c in STEERING_COLOURS.items()
               if (trace.steering[active, b] == k).any()]
    handles.append(Line2D([], [], color="#2ca02c", lw=1, alpha=0.6, label="planned paths"))
    if escape.any():
        handles.append(Line2D([], [], color="#d62728", marker="x", ls="", label="escape (back-up)"))
    if moved.any():
        handles.append(Line2D([], [], color="#000000", marker="*", ls="", ms=10, label="instructor moved it"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=3, frameon=False,
              fontsize=8)
    finish = trace.finish_time[b]
    lap = f"{finish:.1f} s" if np.isfinite(finish) else "did not finish"
    ax.set_title(title or f"{course.name}, goals {'→'.join(map(str, trace.track))}\n{trace.drivers[b]}, "
                 f"assistant {trace.assistants[b]}: {lap}", fontsize=10)
    return ax


def save_lap_png(course: Course, trace: Trace, path, b: int = 0, *, dpi: int = 130) -> Path:
    """Write :func:`draw_lap` to a PNG file and return its path."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(8.5, 9.0))
    try:
        draw_lap(course, trace, b, ax)
        fig.tight_layout()
        fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)
    return path
