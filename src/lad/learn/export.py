"""GLAD to ONNX, for :class:`lad.learn.assistant.LearnedAssistant` (onnxruntime, no learning library at run time).

The graph takes ``scan (B, T, K)`` and ``driver (B, T, 2)`` float32 and returns ``angular (B,)``; B is dynamic.
It is written node by node with the ``onnx`` package's helper API from GLAD's parameters as numpy arrays, named
and shaped as :func:`lad.learn.glad_config.param_shapes` says, so every backend (torch, JAX) exports through the
one path :func:`export_onnx_arrays`. The nodes, in GLAD's order (:mod:`lad.learn.glad`):

* scan path, per frame ``(B T, 1, K)``: circular padding as ``Slice`` + ``Concat``, ``Conv``, ``Relu``,
  ``MaxPool``, for each convolution; flattened to ``(B, T, C L)``;
* the two ``GRU`` ops over time (``linear_before_reset = 1``, torch's formulation; ONNX stacks the gates as
  update, reset, new where torch stacks reset, update, new);
* the last hidden states concatenated, then ``Gemm`` + ``Relu`` per dense layer (dropout is the identity at
  inference) and a last ``Gemm`` to one output.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from lad.core.errors import ConfigError
from lad.learn.glad_config import GladConfig, param_shapes
from lad.learn.run import ONNX

INPUTS, OUTPUT = ("scan", "driver"), "angular"
OPSET = 17


def export_onnx_arrays(arrays: Mapping[str, np.ndarray], config: GladConfig, run: str | Path, *, channels: int,
                       window: int) -> Path:
    """Write ``RUN/model.onnx`` (opset 17) from GLAD's parameters.

    Args:
        arrays: every parameter of :func:`lad.learn.glad_config.param_shapes` by name, of that shape (numpy or
            anything ``np.asarray`` takes: torch's ``state_dict`` as numpy, JAX arrays).
        config: the architecture the parameters belong to.
        run: the run directory (created if missing).
        channels: K, the scan channels of a frame.
        window: T, the frames of a window (the graph's fixed time axis).

    Returns:
        The path of the written model.

    Raises:
        ConfigError: a parameter missing, unexpected or of the wrong shape.
    """
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    if window < 1:
        raise ConfigError("export", "window", window, "at least one frame")
    weights = _checked_arrays(arrays, param_shapes(config, channels))
    nodes: list = []
    initializers = [numpy_helper.from_array(value, name) for name, value in weights.items()]

    def constant(name: str, values) -> str:
        initializers.append(numpy_helper.from_array(np.asarray(values, dtype=np.int64), name))
        return name

    def node(op: str, inputs: list[str], output: str, **attributes) -> str:
        nodes.append(helper.make_node(op, inputs, [output], name=output, **attributes))
        return output

    # scan path, each frame on its own: (B, T, K) -> (B T, 1, K)
    x = node("Reshape", ["scan", constant("frames_shape", [-1, 1, channels])], "frames")
    positions = channels
    for i, (kernel, pool) in enumerate(zip(config.conv_kernels, config.pools, strict=True)):
        conv = f"scan_conv.{3 * i}.conv"
        pad = kernel // 2
        if pad:  # circular "same" padding: the last `pad` positions, the frame, the first `pad` positions
            axis = constant(f"{conv}.pad_axis", [2])
            tail = node("Slice", [x, constant(f"{conv}.tail_start", [positions - pad]),
                                  constant(f"{conv}.tail_end", [positions]), axis], f"{conv}.tail")
            head = node("Slice", [x, constant(f"{conv}.head_start", [0]), constant(f"{conv}.head_end", [pad]), axis],
                        f"{conv}.head")
            x = node("Concat", [tail, x, head], f"{conv}.padded", axis=2)
        x = node("Conv", [x, f"{conv}.weight", f"{conv}.bias"], f"{conv}.out", kernel_shape=[kernel])
        x = node("Relu", [x], f"{conv}.relu")
        x = node("MaxPool", [x], f"{conv}.pool", kernel_shape=[pool], strides=[pool])
        positions //= pool
    features = config.conv_filters[-1] * config.final_positions
    x = node("Reshape", [x, constant("features_shape", [-1, window, features])], "features")  # (B, T, C L)

    # the GRUs over time; ONNX's GRU reads (T, B, F)
    states = []
    for name, inputs, hidden in (("scan_gru", x, config.scan_hidden), ("driver_gru", "driver", config.driver_hidden)):
        W, R, B = _onnx_gru_weights(weights, name, hidden)
        initializers += [numpy_helper.from_array(W, f"{name}.W"), numpy_helper.from_array(R, f"{name}.R"),
                         numpy_helper.from_array(B, f"{name}.B")]
        sequence = node("Transpose", [inputs], f"{name}.time_major", perm=[1, 0, 2])
        nodes.append(helper.make_node("GRU", [sequence, f"{name}.W", f"{name}.R", f"{name}.B"],
                                      ["", f"{name}.last"], name=name, hidden_size=hidden, linear_before_reset=1))
        states.append(node("Squeeze", [f"{name}.last", constant(f"{name}.direction_axis", [0])], f"{name}.state"))
    x = node("Concat", states, "merged", axis=1)  # (B, H_s + H_d)

    # dense head; dropout is the identity at inference
    layers = len(config.dense) + 1
    for i in range(layers):
        x = node("Gemm", [x, f"head.{3 * i}.weight", f"head.{3 * i}.bias"], f"head.{3 * i}.out", transB=1)
        if i < layers - 1:
            x = node("Relu", [x], f"head.{3 * i}.relu")
    node("Squeeze", [x, constant("output_axis", [1])], OUTPUT)

    graph = helper.make_graph(
        nodes, "glad",
        [helper.make_tensor_value_info("scan", TensorProto.FLOAT, ["batch", window, channels]),
         helper.make_tensor_value_info("driver", TensorProto.FLOAT, ["batch", window, 2])],
        [helper.make_tensor_value_info(OUTPUT, TensorProto.FLOAT, ["batch"])],
        initializer=initializers)
    model = helper.make_model(graph, producer_name="lad", opset_imports=[helper.make_opsetid("", OPSET)],
                              doc_string=f"GLAD: scan (B, {window}, {channels}), driver (B, {window}, 2) -> (B,)")
    model.ir_version = 8  # the IR of opset 17, which every onnxruntime >= 1.17 reads
    onnx.checker.check_model(model, full_check=True)
    path = Path(run) / ONNX
    path.parent.mkdir(parents=True, exist_ok=True)
    onnx.save_model(model, str(path))
    return path


def _checked_arrays(arrays: Mapping[str, np.ndarray], shapes: Mapping[str, tuple[int, ...]]) -> dict[str, np.ndarray]:
    """``arrays`` as float32 numpy, after checking they are exactly the parameters ``shapes`` names."""
    missing, unexpected = sorted(set(shapes) - set(arrays)), sorted(set(arrays) - set(shapes))
    if missing or unexpected:
        raise ConfigError("export", "parameters", problem=f"missing {missing}, unexpected {unexpected}",
                          expected="exactly the names of lad.learn.glad_config.param_shapes for this GladConfig")
    out = {}
    for name, shape in shapes.items():
        value = np.asarray(arrays[name], dtype=np.float32)
        if value.shape != shape:
            raise ConfigError("export", name, value.shape, f"shape {shape} (param_shapes for this GladConfig)")
        out[name] = value
    return out


def _onnx_gru_weights(weights: Mapping[str, np.ndarray], name: str, hidden: int):
    """A torch-layout GRU's weights as ONNX's ``W (1, 3H, in)``, ``R (1, 3H, H)``, ``B (1, 6H)``: the gates
    reordered from torch's (reset, update, new) to ONNX's (update, reset, new)."""
    order = np.concatenate([np.arange(hidden, 2 * hidden), np.arange(hidden), np.arange(2 * hidden, 3 * hidden)])
    W = weights[f"{name}.weight_ih_l0"][order][None]
    R = weights[f"{name}.weight_hh_l0"][order][None]
    B = np.concatenate([weights[f"{name}.bias_ih_l0"][order], weights[f"{name}.bias_hh_l0"][order]])[None]
    return W, R, B


def export_onnx(model, run: str | Path, *, window: int) -> Path:
    """Write ``RUN/model.onnx`` from a torch :class:`lad.learn.glad.GladNet` (its ``state_dict`` through
    :func:`export_onnx_arrays`)."""
    arrays = {name: value.detach().cpu().numpy() for name, value in model.state_dict().items()}
    return export_onnx_arrays(arrays, model.config, run, channels=model.channels, window=window)


def onnx_model(path, *, threads: int = 1):
    """An onnxruntime InferenceSession on one thread (what the 10 Hz loop and the benchmark use) of the model
    file ``path`` or of an ``onnx.ModelProto``."""
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.log_severity_level = 3
    source = path.SerializeToString() if hasattr(path, "SerializeToString") else str(path)
    return ort.InferenceSession(source, options, providers=["CPUExecutionProvider"])


class StreamingGlad(NamedTuple):
    """An exported GLAD graph cut in two, for a loop that slides its window one frame a tick: the scan encoder
    of one frame (``frames (N, 1, K)`` -> ``encoded (N, C, L)``) and the decider on a window of encoded frames
    and sticks (``features (B, T, C L)``, ``driver (B, T, 2)`` -> ``angular (B,)``). Each frame's convolutions
    then run once, not once per window that holds it; the two parts are the graph's own nodes, so they compute
    what the whole graph computes, number for number (``tests/learn/test_export.py``)."""

    encoder: Any  # onnxruntime.InferenceSession
    decider: Any
    encoded: str  # the encoder's output
    window: int  # T


def onnx_streaming(path: str | Path, *, threads: int = 1) -> StreamingGlad:
    """``RUN/model.onnx`` (written by :func:`export_onnx_arrays`) as a :class:`StreamingGlad`, on ``threads``."""
    import onnx
    from onnx.utils import Extractor

    model = onnx.shape_inference.infer_shapes(onnx.load(str(path)))
    encoded = [n.output[0] for n in model.graph.node if n.op_type == "MaxPool"][-1]  # the last pooling's output
    window = model.graph.input[0].type.tensor_type.shape.dim[1].dim_value
    parts = Extractor(model)
    return StreamingGlad(onnx_model(parts.extract_model(["frames"], [encoded]), threads=threads),
                         onnx_model(parts.extract_model(["features", "driver"], [OUTPUT]), threads=threads),
                         encoded, window)


def onnx_parity(model, path: str | Path, scan: np.ndarray, driver: np.ndarray) -> float:
    """Largest absolute difference between a torch :class:`lad.learn.glad.GladNet` (in eval mode) and
    onnxruntime on ``scan (B, T, K)``, ``driver (B, T, 2)``."""
    import torch

    model.eval()
    with torch.no_grad():
        expected = model(torch.from_numpy(scan), torch.from_numpy(driver)).numpy()
    got = onnx_model(path).run([OUTPUT], {"scan": scan, "driver": driver})[0]
    return float(np.max(np.abs(expected - got)))
