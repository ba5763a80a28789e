"""Pictures of disabilities: the distortion map over the joystick square, as in the thesis' fig. 5.3 (matplotlib).

Example:
    >>> from lad.agents.disabilities import get_disability
    >>> save_distortion_png(get_disability("driver-1"), "driver-1.png")  # doctest: +SKIP
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never open a window

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402

from lad.agents.disabilities import component_summary  # noqa: E402
from lad.agents.disability import Disability, distortion_map  # noqa: E402


def draw_distortion_map(disability: Disability, ax: Axes | None = None, *, n: int = 201,
                        levels: Mapping[str, float] | None = None, vmax: float | None = None,
                        colorbar: bool = True) -> Axes:
    """Draw the deterministic angular offset of ``disability`` over the (linear, angular) input square.

    Colour is executed minus intended angular command (red: pushed left, blue: pushed right), with the zero
    contour drawn; the title gives the name and description, and the components are listed underneath.

    Args:
        disability: the disability to draw.
        ax: axes to draw into (a new figure when None).
        n: samples per axis.
        levels: optional gains by component name.
        vmax: the colour scale's half-range [joystick units]; by default the map's largest |offset|.
        colorbar: add a colour bar.

    Returns:
        The axes.
    """
    offsets = distortion_map(disability, n, levels=levels)  # (n, n), rows angular, columns linear
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 6.4))
    if vmax is None:
        vmax = max(0.05, float(np.ceil(np.max(np.abs(offsets)) * 20.0) / 20.0))
    image = ax.imshow(offsets, origin="lower", extent=(-1.0, 1.0, -1.0, 1.0), cmap="RdBu_r", vmin=-vmax,
                      vmax=vmax, interpolation="bilinear", aspect="equal")
    axis = np.linspace(-1.0, 1.0, n)
    if np.any(offsets > 0) and np.any(offsets < 0):
        ax.contour(axis, axis, offsets, levels=[0.0], colors="black", linewidths=0.8, linestyles="--")
    ax.axhline(0.0, color="grey", linewidth=0.5)
    ax.axvline(0.0, color="grey", linewidth=0.5)
    ax.set_xlabel("intended linear command  (−1 reverse … +1 forward)")
    ax.set_ylabel("intended angular command  (−1 right … +1 left)")
    ax.set_xticks(np.linspace(-1.0, 1.0, 5))
    ax.set_yticks(np.linspace(-1.0, 1.0, 5))
    description = textwrap.fill(disability.description, 58) if disability.description else ""
    ax.set_title(disability.name + (f"\n{description}" if description else ""), fontsize=10)
    components = getattr(disability, "components", ())
    if components:
        text = "\n".join(textwrap.fill(f"{k + 1}. {component_summary(c)}", 90, subsequent_indent="    ")
                         for k, c in enumerate(components))
        text += "\ncolour: the deterministic offset; zero-mean noise and tremor are not drawn"
        ax.annotate(text, xy=(0.0, -0.13), xycoords="axes fraction", va="top", ha="left", fontsize=7.5,
                    family="monospace")
    if colorbar:
        bar = ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04)
        bar.set_label("angular offset added  [joystick units, + = left]")
    return ax


def save_distortion_png(disability: Disability, path: str | Path, *, n: int = 201,
                        levels: Mapping[str, float] | None = None, dpi: int = 120) -> Path:
    """Write :func:`draw_distortion_map` of ``disability`` to a PNG file and return its path."""
    path = Path(path)
    fig, ax = plt.subplots(figsize=(6.6, 7.2))
    try:
        draw_distortion_map(disability, ax, n=n, levels=levels)
        fig.tight_layout()
        fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)
    return path
