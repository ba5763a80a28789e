"""GLAD to ONNX, for :class:`lad.learn.assistant.LearnedAssistant` (onnxruntime, no torch at run time).

The graph takes ``scan (B, T, K)`` and ``driver (B, T, 2)`` float32 and returns ``angular (B,)``; B is dynamic.
:func:`onnx_parity` checks torch against onnxruntime on given inputs (the tests require 1e-5).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch

from lad.learn.glad import GladNet
from lad.learn.glad_config import GladConfig
from lad.learn.run import ONNX

INPUTS, OUTPUT = ("scan", "driver"), "angular"


def export_onnx(model: GladNet, run: str | Path, *, window: int) -> Path:
    """Write ``RUN/model.onnx`` (opset 17) from a trained network (exported in eval mode)."""
    path = Path(run) / ONNX
    path.parent.mkdir(parents=True, exist_ok=True)
    model.eval()
    example = (torch.zeros(1, window, model.channels), torch.zeros(1, window, 2))
    kwargs = dict(input_names=list(INPUTS), output_names=[OUTPUT], opset_version=17,
                  dynamic_axes={"scan": {0: "batch"}, "driver": {0: "batch"}, OUTPUT: {0: "batch"}})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the GRU's batch_first tracer warnings
        try:
            torch.onnx.export(model, example, str(path), dynamo=False, **kwargs)
        except TypeError:  # torch without the dynamo switch
            torch.onnx.export(model, example, str(path), **kwargs)
    return path


def export_onnx_arrays(arrays: Mapping[str, np.ndarray], config: GladConfig, run: str | Path, *, channels: int,
                       window: int) -> Path:
    """Write ``RUN/model.onnx`` from GLAD's parameters as numpy arrays (the torch ``state_dict``'s names and
    shapes, :func:`lad.learn.glad_config.param_shapes`), whichever backend trained them."""
    model = GladNet(config, channels=channels)
    model.load_state_dict({k: torch.from_numpy(np.array(v, dtype=np.float32)) for k, v in arrays.items()})
    return export_onnx(model, run, window=window)


def onnx_session(path: str | Path, *, threads: int = 1):
    """An onnxruntime session on one thread (what the 10 Hz loop and the benchmark use)."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.log_severity_level = 3
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def onnx_parity(model: GladNet, path: str | Path, scan: np.ndarray, driver: np.ndarray) -> float:
    """Largest absolute difference between torch and onnxruntime outputs on ``scan``, ``driver``."""
    model.eval()
    with torch.no_grad():
        expected = model(torch.from_numpy(scan), torch.from_numpy(driver)).numpy()
    got = onnx_session(path).run([OUTPUT], {"scan": scan, "driver": driver})[0]
    return float(np.max(np.abs(expected - got)))
