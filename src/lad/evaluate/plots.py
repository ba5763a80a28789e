"""Pictures of courses: obstacles, numbered goals with their headings, tracks and a scale bar (matplotlib).

Example:
    >>> from lad.world.catalogue import get_course
    >>> save_course_png(get_course("test"), "test.png")  # doctest: +SKIP
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never open a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import FancyArrowPatch, Patch  # noqa: E402
from matplotlib.transforms import Affine2D  # noqa: E402
from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar  # noqa: E402

# A course of more segments (a traced SLAM map of a whole building) is drawn from its filled cells only: its
# outlines are finer than the picture's pixels, and matplotlib's 150,000 lines took ~300 MB to draw.
OUTLINE_LIMIT = 20_000
# A map of more cells a side is drawn from blocks of cells (a picture is about a thousand pixels wide):
# matplotlib colours and resamples the array it is given as float RGBA, 290 MB for a 2,000 x 2,000 map.
DRAWN_CELLS = 1024

from lad.world.course import Course  # noqa: E402

TRACK_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf")
_OBSTACLE = "#3a3a3a"
_UNKNOWN = "#c8c8c8"
_GREY_FREE = "#f3dcae"  # grey in the map's image, free under its own free_thresh
_GOAL = "#f2b600"


def _scale_length(extent: float) -> float:
    """A round scale-bar length [m] of about a fifth of ``extent`` [m]."""
    target = extent / 5.0
    for step in (0.5, 1, 2, 5, 10, 20, 50, 100):
        if step >= target:
            return float(step)
    return float(10 ** math.ceil(math.log10(target)))


def _coarsened(cells: np.ndarray, limit: int) -> tuple[np.ndarray, int]:
    """``cells`` ``(H, W)`` (0 free, 1 obstacle, 2 unknown, 3 grey but free) in blocks of ``factor`` x ``factor``
    so that no side exceeds ``limit``, and that factor (1: the cells as they are). A block shows the most
    telling cell in it (an obstacle over unknown over grey over free), so a wall one cell thin stays drawn;
    the last blocks of a row or column that the map does not fill count the missing cells free."""
    factor = max(1, -(-max(cells.shape) // limit))
    if factor == 1:
        return cells, 1
    rank = np.array([0, 3, 2, 1], dtype=np.int8)[cells]  # free < grey < unknown < obstacle
    h, w = -(-cells.shape[0] // factor), -(-cells.shape[1] // factor)
    padded = np.zeros((h * factor, w * factor), dtype=np.int8)
    padded[:cells.shape[0], :cells.shape[1]] = rank
    blocks = padded.reshape(h, factor, w, factor).max(axis=(1, 3))
    return np.array([0, 3, 2, 1], dtype=np.int8)[blocks], factor  # (the ranking is its own inverse)


def grey_free_of(course: Course) -> np.ndarray | None:
    """``(H, W)`` the cells of a map_server course that its thresholds count free though their pixels are as grey
    as map_saver's unknown (:func:`lad.world.mapserver.grey_free_cells`); None for other courses."""
    if course.map_source.kind != "map_server":
        return None
    from lad.world.mapserver import grey_free_cells

    return grey_free_cells(course.map_source.map_server)


def draw_course(course: Course, ax: Axes | None = None, *, tracks: bool = True, goals: bool = True,
                scale_bar: bool = True, labels: bool = True, title: bool = True) -> Axes:
    """Draw ``course`` into ``ax`` (a new figure when None) and return the axes.

    Obstacles are filled from the grid (unknown cells light grey; on a map_server map, cells whose pixels are
    unknown grey but that the map's own ``free_thresh`` counts as free in pale amber, with a legend saying so)
    and outlined by the exact segments; goals
    are numbered discs with an arrow along their heading and their label; each track is a chain of arrows
    from goal to goal in its own colour, listed in the legend with its length.

    Args:
        course: the course.
        ax: axes to draw into.
        tracks: draw the tracks.
        goals: draw the goals.
        scale_bar: draw a scale bar in metres.
        labels: write each goal's label next to it.
        title: write the course's name and description above the map.
    """
    grid = course.grid
    width, height = grid.size_m
    if ax is None:
        aspect = height / max(width, 1e-9)
        _, ax = plt.subplots(figsize=(10.0, max(4.0, min(16.0, 10.0 * aspect)) + 1.2))
    o = grid.origin
    cells = np.zeros(grid.shape, dtype=np.int8)  # 0 free, 1 obstacle, 2 unknown, 3 grey but free
    cells[grid.occupancy > 0] = 1
    cells[grid.occupancy < 0] = 2
    grey_free = grey_free_of(course)
    grey_text = ""
    if grey_free is not None:
        from lad.world.mapserver import read_map_yaml

        cells[grey_free] = 3
        grey_text = (f"unknown grey, free under the map's free_thresh "
                     f"{read_map_yaml(course.map_source.map_server).free_thresh:g}")
    drawn, factor = _coarsened(cells, DRAWN_CELLS)
    palette = ListedColormap(["white", _OBSTACLE, _UNKNOWN, _GREY_FREE])
    block = factor * grid.resolution  # [m] side of a drawn block
    extent = (o.x, o.x + drawn.shape[1] * block, o.y, o.y + drawn.shape[0] * block)
    image = ax.imshow(drawn, origin="lower", extent=extent, interpolation="nearest", cmap=palette, vmin=0, vmax=3,
                      zorder=0)
    kinds = [(2, _UNKNOWN, "unknown"), (3, _GREY_FREE, grey_text)]
    shown = [Patch(facecolor=colour, edgecolor="#888888", label=text) for value, colour, text in kinds
             if (cells == value).any()]

    if o.yaw:
        image.set_transform(Affine2D().rotate_around(o.x, o.y, o.yaw) + ax.transData)
    seg = course.segments
    if len(seg) <= OUTLINE_LIMIT:
        ax.add_collection(LineCollection(seg.reshape(-1, 2, 2), colors="black", linewidths=0.6, zorder=1))
    size = max(width, height)
    handles = _draw_tracks(ax, course, size) if tracks and course.tracks else []
    if handles or shown:
        ax.legend(handles=handles + shown, loc="upper left", bbox_to_anchor=(0.0, -0.075), ncol=2, fontsize=8,
                  frameon=False, borderaxespad=0.0)
    if goals:
        _draw_goals(ax, course, size, labels)
    corners = np.array([[0, 0], [width, 0], [width, height], [0, height]])
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    corners = corners @ np.array([[c, s], [-s, c]]) + [o.x, o.y]
    pad = 0.02 * size
    ax.set_xlim(corners[:, 0].min() - pad, corners[:, 0].max() + pad)
    ax.set_ylim(corners[:, 1].min() - pad, corners[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if scale_bar:
        length = _scale_length(size)
        # Below the map, on the right, level with the tracks' legend.
        bar = AnchoredSizeBar(ax.transData, length, f"scale: {length:g} m", "upper right", pad=0.2, borderpad=0.0,
                              sep=3, frameon=False, size_vertical=0.004 * size, color="black", label_top=True,
                              fontproperties={"size": 8}, bbox_to_anchor=(1.0, -0.075),
                              bbox_transform=ax.transAxes)
        ax.add_artist(bar)
    if not title:
        return ax
    lines = textwrap.wrap(course.description, 100) if course.description else []
    ax.set_title(course.name, fontsize=13, fontweight="bold", pad=6 + 12 * len(lines))
    if lines:
        ax.annotate("\n".join(lines), xy=(0.5, 1.0), xycoords="axes fraction", xytext=(0, 4),
                    textcoords="offset points", ha="center", va="bottom", fontsize=9)
    return ax


def _draw_goals(ax: Axes, course: Course, size: float, labels: bool) -> None:
    radius = 0.018 * size  # [m] of the numbered disc
    arrow = 2.6 * radius
    for gid in course.goal_ids:
        g = course.goals[gid]
        dx, dy = math.cos(g.yaw), math.sin(g.yaw)
        ax.annotate("", xy=(g.x + arrow * dx, g.y + arrow * dy), xytext=(g.x, g.y),
                    arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 1.2, "shrinkA": 0, "shrinkB": 0},
                    zorder=4)
        ax.add_patch(plt.Circle((g.x, g.y), radius, facecolor=_GOAL, edgecolor="black", lw=0.8, zorder=5))
        ax.text(g.x, g.y, str(gid), ha="center", va="center", fontsize=7, fontweight="bold", zorder=6)
        if labels and gid in course.labels:
            # The label goes behind the wheelchair, away from its heading arrow.
            ux, uy = -dx, -dy
            ha = "right" if ux < -0.5 else "left" if ux > 0.5 else "center"
            va = "top" if uy < -0.5 else "bottom" if uy > 0.5 else "center"
            ax.text(g.x + 1.25 * radius * ux, g.y + 1.25 * radius * uy, course.labels[gid], fontsize=6.5,
                    ha=ha, va=va, zorder=6,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})


def _draw_tracks(ax: Axes, course: Course, size: float) -> list[Line2D]:
    """Draw each track's arrows; returns their legend entries."""
    handles = []
    for k, (tid, track) in enumerate(course.tracks.items()):
        colour = TRACK_COLOURS[k % len(TRACK_COLOURS)]
        bend = 0.12 + 0.1 * k  # separate the tracks' arrows where they share a leg
        for a, b in zip(track[:-1], track[1:], strict=True):
            pa, pb = course.goals[a], course.goals[b]
            ax.add_patch(FancyArrowPatch((pa.x, pa.y), (pb.x, pb.y), connectionstyle=f"arc3,rad={bend}",
                                         arrowstyle="-|>", mutation_scale=9, color=colour, lw=0.9,
                                         alpha=0.7, shrinkA=7, shrinkB=7, zorder=3))
        length = float(course.leg_lengths(tid).sum())
        handles.append(Line2D([], [], color=colour, lw=1.5,
                              label=f"track {tid}: {len(track)} goals, {length:.0f} m straight-line"))
    return handles


def save_course_png(course: Course, path, *, dpi: int = 150, **kwargs) -> Path:
    """Draw ``course`` (see :func:`draw_course`; keyword arguments go there) and save it as a PNG."""
    path = Path(path)
    ax = draw_course(course, **kwargs)
    fig = ax.figure
    try:
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
    finally:
        plt.close(fig)
    return path
