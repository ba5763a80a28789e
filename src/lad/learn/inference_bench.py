"""How long the learned assistant takes per tick (DESIGN.md budget: <= 0.5 ms on one core, onnxruntime).

Timed: :meth:`lad.learn.assistant.LearnedAssistant.act` for one wheelchair — the runtime preprocessing of a
720-channel scan (valid average, inversion, the window shift) and one onnxruntime call over the T-frame window
— on one onnxruntime thread. Scans are drawn once (ranges 0.3–12 m with 5 % ``inf`` and 2 % ``nan``) and
cycled, after a warm-up. Without a run, a GLAD of the default configuration (untrained: the cost does not
depend on the weights) is exported to a temporary directory.
"""

from __future__ import annotations

import os
import platform
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from lad.agents.observation import AssistantObservation, RobotObservation


def _observations(n: int, rng: np.random.Generator) -> list[AssistantObservation]:
    out = []
    for k in range(n):
        scan = rng.uniform(0.3, 12.0, (1, 720))
        scan[rng.random((1, 720)) < 0.05] = np.inf
        scan[rng.random((1, 720)) < 0.02] = np.nan
        robot = RobotObservation(0.1 * k, np.zeros((1, 3)), np.zeros((1, 2)), scan, np.zeros(1, bool))
        out.append(AssistantObservation(robot, rng.uniform(-1, 1, (1, 2))))
    return out


def bench_inference(run: str | Path | None = None, *, ticks: int = 2000, repeats: int = 5,
                    progress: Callable[[str], None] | None = None) -> dict:
    """Per-tick times of the learned assistant; returns medians and ranges over ``repeats`` runs [ms]."""
    import onnxruntime
    import torch

    from lad.data.preprocess import PreprocessConfig, RuntimePreprocessor
    from lad.learn.assistant import LearnedAssistant
    from lad.learn.export import export_onnx
    from lad.learn.glad import GladNet
    from lad.learn.glad_config import GladConfig

    rng = np.random.default_rng(0)
    observations = _observations(256, rng)
    with tempfile.TemporaryDirectory() as tmp:
        if run is None:
            torch.manual_seed(0)
            net = GladNet(GladConfig(), channels=72)
            path = export_onnx(net, tmp, window=20)
            assistant = LearnedAssistant(path, PreprocessConfig(), range_max=30.0, name="model:default")
            source = "GLAD, default config (untrained)"
        else:
            assistant = LearnedAssistant.from_run(run)
            source = f"GLAD run {run}"
        parameters = None
        if run is None:
            parameters = int(sum(p.numel() for p in net.parameters()))
        assistant.reset(1, rng)
        for obs in observations * 2:  # warm-up
            assistant.act(obs)
        per_tick, pre_only = [], []
        runtime = RuntimePreprocessor(assistant.preprocess, range_max=30.0)
        runtime.reset(1)
        for r in range(repeats):
            if progress is not None:
                progress(f"run {r + 1}/{repeats}")
            t0 = time.perf_counter()
            for k in range(ticks):
                assistant.act(observations[k % len(observations)])
            per_tick.append((time.perf_counter() - t0) / ticks * 1e3)
            t0 = time.perf_counter()
            for k in range(ticks):
                obs = observations[k % len(observations)]
                runtime.step(obs.robot.scans, obs.driver, None)
            pre_only.append((time.perf_counter() - t0) / ticks * 1e3)
    return {"source": source, "parameters": parameters, "ticks": ticks, "repeats": repeats,
            "tick_ms": float(np.median(per_tick)), "tick_ms_range": [float(min(per_tick)), float(max(per_tick))],
            "preprocess_ms": float(np.median(pre_only)), "target_ms": 0.5,
            "machine": {"cpu": cpu_name(), "python": platform.python_version(), "onnxruntime": onnxruntime.__version__,
                        "torch": torch.__version__, "load_average": round(os.getloadavg()[0], 2)}}


def cpu_name() -> str:
    """The CPU's model name (from /proc/cpuinfo where there is one)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"
