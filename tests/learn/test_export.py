"""The ONNX export from GLAD's parameters as arrays: onnxruntime computes what a plain numpy GLAD computes (and
what the torch network computes where torch is installed), for any batch size; the learned assistant runs it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lad.agents.observation import AssistantObservation, RobotObservation
from lad.apps.cli import main
from lad.core.errors import ConfigError
from lad.data.preprocess import PreprocessConfig, RuntimePreprocessor
from lad.learn.assistant import LearnedAssistant
from lad.learn.export import OUTPUT, export_onnx_arrays, onnx_model
from lad.learn.glad_config import GladConfig, param_shapes
from lad.learn.inference_bench import untrained_parameters

CONFIGS = [GladConfig(), GladConfig(conv_filters=(4, 6), conv_kernels=(7, 1), pools=(6, 3), dense=(16, 8),
                                    scan_hidden=8, driver_hidden=4)]
T, K = 20, 72


def _sigmoid(x):
    return 1.0 / (1.0 + np.exp(-x))


def _gru_last_state(x, w_ih, w_hh, b_ih, b_hh):
    """torch's GRU (gates reset, update, new) over ``x (B, T, in)``, in float64: the last state ``(B, H)``."""
    h = np.zeros((x.shape[0], w_hh.shape[1]))
    for t in range(x.shape[1]):
        gi_r, gi_z, gi_n = np.split(x[:, t] @ w_ih.T + b_ih, 3, axis=1)
        gh_r, gh_z, gh_n = np.split(h @ w_hh.T + b_hh, 3, axis=1)
        r, z = _sigmoid(gi_r + gh_r), _sigmoid(gi_z + gh_z)
        n = np.tanh(gi_n + r * gh_n)
        h = (1 - z) * n + z * h
    return h


def numpy_glad(p: dict, config: GladConfig, scan: np.ndarray, driver: np.ndarray) -> np.ndarray:
    """GLAD written out in numpy, float64, straight from its description (lad.learn.glad): ``(B,)``."""
    p = {k: v.astype(np.float64) for k, v in p.items()}
    B = len(scan)
    x = scan.reshape(B * T, 1, K).astype(np.float64)
    for i, (kernel, pool) in enumerate(zip(config.conv_kernels, config.pools, strict=True)):
        pad = kernel // 2
        padded = np.concatenate([x[..., x.shape[-1] - pad:], x, x[..., :pad]], axis=-1)
        windows = np.lib.stride_tricks.sliding_window_view(padded, kernel, axis=-1)  # (N, C, L, kernel)
        conv = np.einsum("nclk,fck->nfl", windows, p[f"scan_conv.{3 * i}.conv.weight"])
        x = np.maximum(conv + p[f"scan_conv.{3 * i}.conv.bias"][:, None], 0)
        x = x.reshape(*x.shape[:2], -1, pool).max(axis=-1)
    features = x.reshape(B, T, -1)
    states = [_gru_last_state(inp, *(p[f"{name}.{w}_l0"] for w in ("weight_ih", "weight_hh", "bias_ih", "bias_hh")))
              for name, inp in (("scan_gru", features), ("driver_gru", driver.astype(np.float64)))]
    x = np.concatenate(states, axis=1)
    layers = len(config.dense) + 1
    for i in range(layers):
        x = x @ p[f"head.{3 * i}.weight"].T + p[f"head.{3 * i}.bias"]
        if i < layers - 1:
            x = np.maximum(x, 0)
    return x[:, 0]


def _inputs(n: int, rng: np.random.Generator):
    return rng.random((n, T, K), dtype=np.float32), rng.uniform(-1, 1, (n, T, 2)).astype(np.float32)


@pytest.fixture(params=range(len(CONFIGS)), ids=["default", "small"])
def exported(request, tmp_path):
    config = CONFIGS[request.param]
    arrays = untrained_parameters(config, K, np.random.default_rng(request.param))
    arrays = {k: 4 * v for k, v in arrays.items()}  # larger than torch's initial weights: outputs far from 0
    return config, arrays, export_onnx_arrays(arrays, config, tmp_path / "run", channels=K, window=T)


def test_the_graph_is_valid_opset_17_with_a_dynamic_batch(exported):
    import onnx

    _, _, path = exported
    model = onnx.load(str(path))
    onnx.checker.check_model(model, full_check=True)
    assert [o.version for o in model.opset_import if o.domain in ("", "ai.onnx")] == [17]
    assert {n.op_type for n in model.graph.node} >= {"Slice", "Concat", "Conv", "Relu", "MaxPool", "GRU", "Gemm"}
    dims = {v.name: [d.dim_param or d.dim_value for d in v.type.tensor_type.shape.dim]
            for v in (*model.graph.input, *model.graph.output)}
    assert dims == {"scan": ["batch", T, K], "driver": ["batch", T, 2], OUTPUT: ["batch"]}


@pytest.mark.parametrize("batch", [1, 7])
def test_onnxruntime_computes_what_a_numpy_glad_computes(exported, batch):
    config, arrays, path = exported
    scan, driver = _inputs(batch, np.random.default_rng(batch))
    got = onnx_model(path).run([OUTPUT], {"scan": scan, "driver": driver})[0]
    expected = numpy_glad(arrays, config, scan, driver)
    assert got.shape == (batch,) and got.dtype == np.float32
    assert np.std(expected) > 1e-2 or batch == 1  # the outputs differ from window to window
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-5)


@pytest.mark.parametrize("batch", [1, 7])
def test_onnxruntime_computes_what_the_torch_network_computes(exported, batch):
    torch = pytest.importorskip("torch", reason="the torch backend is an optional extra: pip install -e '.[torch]'")
    from lad.learn.export import onnx_parity
    from lad.learn.glad import GladNet

    config, arrays, path = exported
    net = GladNet(config, channels=K)
    net.load_state_dict({k: torch.from_numpy(v) for k, v in arrays.items()})
    scan, driver = _inputs(batch, np.random.default_rng(10 + batch))
    assert onnx_parity(net, path, scan, driver) < 1e-5


def test_the_torch_export_writes_the_same_graph_as_the_arrays(tmp_path):
    torch = pytest.importorskip("torch", reason="the torch backend is an optional extra: pip install -e '.[torch]'")
    from lad.learn.export import export_onnx
    from lad.learn.glad import GladNet

    torch.manual_seed(0)
    config = CONFIGS[1]
    net = GladNet(config, channels=K)
    a = export_onnx(net, tmp_path / "torch", window=T)
    arrays = {k: v.numpy() for k, v in net.state_dict().items()}
    b = export_onnx_arrays(arrays, config, tmp_path / "arrays", channels=K, window=T)
    assert a.read_bytes() == b.read_bytes()


def test_the_learned_assistant_runs_the_exported_model_on_its_runtime_window(exported):
    config, arrays, path = exported
    assistant = LearnedAssistant(path, PreprocessConfig(), range_max=30.0, name="model:test")
    runtime = RuntimePreprocessor(PreprocessConfig(), range_max=30.0)
    rng = np.random.default_rng(5)
    assistant.reset(2, rng)
    runtime.reset(2)
    for k in range(T + 3):
        scans = rng.uniform(0.3, 12.0, (2, 720))
        scans[rng.random((2, 720)) < 0.05] = np.inf
        obs = AssistantObservation(RobotObservation(0.1 * k, np.zeros((2, 3)), np.zeros((2, 2)), scans,
                                                    np.zeros(2, bool)), rng.uniform(-1, 1, (2, 2)))
        got = assistant.act(obs)
        window = runtime.step(obs.robot.scans, obs.driver, None)
    expected = np.clip(numpy_glad(arrays, config, window["scan"], window["driver"]), -1, 1)
    assert got.shape == (2,)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-5)


def test_the_streamed_graph_answers_what_the_whole_graph_answers_on_every_window(exported):
    """Each frame encoded once as it arrives, and kept while it is in the window, gives at every tick (the window
    still padded, full, and again after a reset) the whole graph's answer on the preprocessor's window."""
    _, _, path = exported
    assistant = LearnedAssistant(path, PreprocessConfig(), range_max=30.0, name="model:test")
    whole = onnx_model(path)
    runtime = RuntimePreprocessor(PreprocessConfig(), range_max=30.0)
    rng = np.random.default_rng(8)
    for batch, ticks in ((3, T + 5), (2, 4)):  # the second run starts over with a smaller batch
        assistant.reset(batch, rng)
        runtime.reset(batch)
        for k in range(ticks):
            scans = rng.uniform(0.3, 12.0, (batch, 720))
            scans[rng.random((batch, 720)) < 0.05] = np.inf
            obs = AssistantObservation(RobotObservation(0.1 * k, np.zeros((batch, 3)), np.zeros((batch, 2)), scans,
                                                        np.zeros(batch, bool)), rng.uniform(-1, 1, (batch, 2)))
            got = assistant.act(obs)
            window = runtime.step(obs.robot.scans, obs.driver, None)
            expected = np.clip(whole.run([OUTPUT], {"scan": window["scan"], "driver": window["driver"]})[0], -1, 1)
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-6, err_msg=f"tick {k} of a batch of {batch}")


def test_parameters_of_another_architecture_fail_with_their_name(tmp_path):
    arrays = untrained_parameters(GladConfig(), K, np.random.default_rng(0))
    with pytest.raises(ConfigError, match=r"head\.0\.weight.*\(64, 48\)"):
        export_onnx_arrays({**arrays, "head.0.weight": arrays["head.0.weight"][:, :40]}, GladConfig(), tmp_path,
                           channels=K, window=T)
    with pytest.raises(ConfigError, match="missing.*driver_gru.bias_hh_l0"):
        export_onnx_arrays({k: v for k, v in arrays.items() if k != "driver_gru.bias_hh_l0"}, GladConfig(), tmp_path,
                           channels=K, window=T)
    assert not (tmp_path / "model.onnx").exists()


def test_untrained_parameters_have_torchs_initial_scales():
    config = GladConfig()
    arrays = untrained_parameters(config, K, np.random.default_rng(0))
    assert {k: v.shape for k, v in arrays.items()} == param_shapes(config, K)
    bound = {"scan_conv.0.conv.weight": 1 / 3, "scan_conv.3.conv.weight": 1 / np.sqrt(40),
             "scan_gru.weight_ih_l0": 1 / np.sqrt(32), "driver_gru.bias_hh_l0": 1 / 4, "head.3.bias": 1 / 8}
    for name, b in bound.items():
        assert b * 0.9 < np.abs(arrays[name]).max() <= b, name


def test_lad_bench_inference_runs_without_a_run(capsys):
    assert main(["bench", "inference", "--ticks", "20", "--repeats", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["parameters"] == sum(int(np.prod(s)) for s in param_shapes(GladConfig(), K).values()) == 24065
    assert 0 < result["preprocess_ms"] < result["tick_ms"]
