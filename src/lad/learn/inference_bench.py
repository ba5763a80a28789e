"""How long the learned assistant takes per tick (DESIGN.md budget: <= 0.5 ms on one core, onnxruntime).

Timed: :meth:`lad.learn.assistant.LearnedAssistant.act` for one wheelchair — the runtime preprocessing of a
720-channel scan (valid average, inversion, the window shift) and one onnxruntime call over the T-frame window
— on one onnxruntime thread. Scans are drawn once (ranges 0.3–12 m with 5 % ``inf`` and 2 % ``nan``) and
cycled, after a warm-up. Without a run, a GLAD of the default configuration with random weights
(:func:`untrained_parameters`; the cost does not depend on the weights) is exported to a temporary directory
through :func:`lad.learn.export.export_onnx_arrays`: no learning library is needed.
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
from lad.learn.glad_config import GladConfig, param_shapes


def untrained_parameters(config: GladConfig, channels: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """GLAD's parameters (:func:`lad.learn.glad_config.param_shapes`) drawn as torch initialises its layers:
    uniform in ``±1 / sqrt(fan_in)``, where fan_in is ``in × kernel`` for a convolution, ``in`` for a dense
    layer and H for a GRU's weights and biases. float32.

    Example:
        >>> p = untrained_parameters(GladConfig(), 72, np.random.default_rng(0))
        >>> p["head.0.weight"].shape, bool(abs(p["head.0.weight"]).max() <= 48 ** -0.5)
        ((64, 48), True)
    """
    shapes = param_shapes(config, channels)
    out = {}
    for name, shape in shapes.items():
        if "_gru." in name:
            fan_in = shape[0] // 3  # H, for the weights and the biases
        else:
            fan_in = int(np.prod(shapes[name.rsplit(".", 1)[0] + ".weight"][1:]))
        bound = 1.0 / np.sqrt(fan_in)
        out[name] = rng.uniform(-bound, bound, shape).astype(np.float32)
    return out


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

    from lad.data.preprocess import PreprocessConfig, RuntimePreprocessor
    from lad.learn.assistant import LearnedAssistant
    from lad.learn.export import export_onnx_arrays

    rng = np.random.default_rng(0)
    observations = _observations(256, rng)
    parameters = None
    with tempfile.TemporaryDirectory() as tmp:
        if run is None:
            config = GladConfig()
            arrays = untrained_parameters(config, 72, np.random.default_rng(0))
            path = export_onnx_arrays(arrays, config, tmp, channels=72, window=20)
            assistant = LearnedAssistant(path, PreprocessConfig(), range_max=30.0, name="model:default")
            source = "GLAD, default config (untrained)"
            parameters = int(sum(a.size for a in arrays.values()))
        else:
            assistant = LearnedAssistant.from_run(run)
            source = f"GLAD run {run}"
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
                        "load_average": round(os.getloadavg()[0], 2)}}


def cpu_name() -> str:
    """The CPU's model name (from /proc/cpuinfo where there is one)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"
