"""A learned assistant in the loop: GLAD's ONNX export run by onnxruntime, tick by tick.

Each tick the assistant receives what the robot has (:class:`lad.agents.observation.AssistantObservation`): the
merged scan and the driver's executed stick. It feeds them to the dataset's own
:class:`lad.data.preprocess.RuntimePreprocessor` — the same valid average, inversion and window padding the
dataset builder used — and runs the network on the last ``T`` frames. The window slides one frame a tick, so
each frame's scan encoding is computed once, when it arrives, and kept for the ``T`` ticks its frame stays in the
window (:class:`lad.learn.export.StreamingGlad`); the network's answer is the one the whole graph gives on the
window. It never reads the driver's intended command. The loop's tick (0.1 s) must equal the dataset's frame
period, as it does for lad's simulator.

Example:
    >>> from lad.triad.loop import Seat  # doctest: +SKIP
    >>> seat = Seat(driver="driver-3", assistant=LearnedAssistant.from_run("out/runs/glad"))  # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lad.agents.observation import AssistantObservation
from lad.core.errors import NotFoundError
from lad.data.preprocess import PreprocessConfig, RuntimePreprocessor
from lad.learn.export import OUTPUT, onnx_streaming
from lad.learn.run import ONNX, read_config, read_summary

PREFIX = "model:"


class LearnedAssistant:
    """An :class:`lad.agents.assistant.Assistant` backed by a trained run's ``model.onnx``.

    Args:
        onnx_path: the exported network.
        preprocess: the dataset's preprocessing.
        range_max: [m] the scan's nominal maximum range in the dataset.
        name: the name in traces and tables.
        threads: onnxruntime threads (1: one core, as benchmarked).
    """

    def __init__(self, onnx_path: str | Path, preprocess: PreprocessConfig, *, range_max: float,
                 name: str = "model", threads: int = 1):
        self.name = name
        self.preprocess = preprocess
        self.model = onnx_streaming(onnx_path, threads=threads)
        self.runtime = RuntimePreprocessor(preprocess, range_max=range_max)
        self._encoded: np.ndarray | None = None  # (B, T, C L) float32: the window's frames, encoded

    @classmethod
    def from_run(cls, run: str | Path, *, threads: int = 1) -> LearnedAssistant:
        """The assistant of a GLAD run directory written by ``lad train --model glad``."""
        run = Path(run)
        config, summary = read_config(run), read_summary(run)
        if config.get("model") != "glad" or not (run / ONNX).exists():
            raise NotFoundError(f"{run} holds no exported GLAD network ({ONNX}); only GLAD runs deploy: train one "
                                "with `lad train DATASET --model glad --out RUN`")
        preprocess = PreprocessConfig(**summary["preprocess"]) if summary.get("preprocess") else PreprocessConfig()
        return cls(run / ONNX, preprocess, range_max=float(summary["range_max"]), name=f"{PREFIX}{run.name}",
                   threads=threads)

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        """Forget the window; prepare for ``batch_size`` wheelchairs."""
        self.runtime.reset(batch_size)
        self._encoded = None

    def act(self, observation: AssistantObservation) -> np.ndarray:
        """The angular stick ``(B,)`` in [-1, 1] from the last T ticks of scans and driver sticks."""
        window = self.runtime.step(observation.robot.scans, observation.driver, None)
        newest = np.ascontiguousarray(window["scan"][:, -1:])  # (B, 1, K): the frame that just arrived
        encoded = self.model.encoder.run([self.model.encoded], {"frames": newest})[0].reshape(len(newest), -1)
        if self._encoded is None:  # the first frame fills the window, as the preprocessor pads it
            self._encoded = np.repeat(encoded[:, None], self.model.window, axis=1)
        else:
            self._encoded[:, :-1] = self._encoded[:, 1:]
            self._encoded[:, -1] = encoded
        angular = self.model.decider.run([OUTPUT], {"features": self._encoded, "driver": window["driver"]})[0]
        return np.clip(angular.astype(np.float64), -1.0, 1.0)


def assistant_from_name(name: str) -> LearnedAssistant | None:
    """``"model:RUN"`` as a :class:`LearnedAssistant`; None for any other name (built-in assistants)."""
    if not name.startswith(PREFIX):
        return None
    return LearnedAssistant.from_run(name[len(PREFIX):])
