"""A picture of one dataset episode over time: the driver's stick, the target, the help flag and the scan."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def save_signals_png(frames: dict[str, np.ndarray], path: str | Path, *, title: str = "") -> Path:
    """Draw an episode's frames (columns of :meth:`lad.data.dataset.LadDataset.frames`) into ``path``."""
    time = frames["timestamp"]
    fig, axes = plt.subplots(4, 1, figsize=(11, 8), sharex=True, gridspec_kw={"height_ratios": [1, 1, 0.4, 2]})
    driver = frames["observation.driver"]
    axes[0].plot(time, driver[:, 0], label="driver linear", color="#2ca02c")
    axes[0].plot(time, driver[:, 1], label="driver angular", color="#1f77b4")
    axes[0].set_ylabel("stick [-1, 1]")
    axes[0].legend(loc="upper right", fontsize=8)
    axes[1].plot(time, frames["action"][:, 0], label="target: assistant angular", color="#ff7f0e")
    axes[1].plot(time, driver[:, 1], label="driver angular", color="#1f77b4", alpha=0.4)
    axes[1].set_ylabel("angular [-1, 1]")
    axes[1].legend(loc="upper right", fontsize=8)
    axes[2].fill_between(time, frames["help"].astype(float), step="post", color="#d62728", alpha=0.6)
    axes[2].set_ylabel("help")
    axes[2].set_yticks([0, 1])
    scan = frames["observation.scan"]
    k = scan.shape[1]
    extent = (float(time[0]), float(time[-1]) if len(time) > 1 else 1.0, -180.0, 180.0)
    image = axes[3].imshow(np.roll(scan, k // 2, axis=1).T[::-1], aspect="auto", extent=extent, cmap="magma",
                           vmin=0.0, vmax=1.0, interpolation="nearest")
    axes[3].set_ylabel("scan direction [deg]")
    axes[3].set_xlabel("time [s]")
    fig.colorbar(image, ax=axes[3], label="nearness (1 = touching)", pad=0.01)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
