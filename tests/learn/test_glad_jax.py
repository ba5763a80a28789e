"""The JAX backend against the torch one: the same weights give the same predictions, loss and gradients, one
Adam step moves the weights as torch's does; training keeps the best epoch, repeats bit for bit from its seed,
pre-trains, and a JAX-trained run drives a lap through its ONNX export."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lad.learn.backend_jax import configure_threads

configure_threads(1)  # before jax is imported: one XLA thread, as the tests' torch

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from lad.apps.cli import main  # noqa: E402
from lad.learn import glad_jax  # noqa: E402
from lad.learn.assistant import LearnedAssistant  # noqa: E402
from lad.learn.batches import epoch_batches, frame_capacity, gather, pad_batch  # noqa: E402
from lad.learn.export import OUTPUT, onnx_model  # noqa: E402
from lad.learn.glad_config import GladConfig, param_shapes  # noqa: E402
from lad.learn.inputs import load_training_data  # noqa: E402
from lad.learn.run import read_params  # noqa: E402
from lad.learn.train import TrainConfig, predict, train_glad  # noqa: E402

SMALL = GladConfig(conv_filters=(8, 16, 16), conv_kernels=(9, 5, 3), scan_hidden=24, driver_hidden=8, dense=(32,),
                   dropout=0.1)
JAX = TrainConfig(backend="jax", batch_size=32, run_length=8)


@pytest.fixture(scope="module")
def data(small_dataset):
    return load_training_data(small_dataset)


@pytest.fixture(scope="module")
def run(data, tmp_path_factory):
    out = tmp_path_factory.mktemp("jax") / "glad"
    result = train_glad(data, out, model_config=SMALL,
                        train_config=dataclasses.replace(JAX, max_epochs=2, max_train_samples=1000))
    return out, result


def _torch_net(params, config=None):
    torch = pytest.importorskip("torch")
    from lad.learn.glad import GladNet

    net = GladNet(config or GladConfig(), channels=72)
    net.load_state_dict({k: torch.from_numpy(v.copy()) for k, v in params.items()})
    return net.eval()


def test_fresh_parameters_have_the_torch_names_shapes_and_default_bounds():
    params = glad_jax.init_params(GladConfig(), 72, np.random.default_rng(0))
    assert {k: v.shape for k, v in params.items()} == param_shapes(GladConfig(), 72)
    assert all(v.dtype == np.float32 for v in params.values())
    # torch's defaults: +-1/sqrt(fan_in), fan_in = in x kernel (conv), in (dense), hidden (GRU)
    assert np.abs(params["scan_conv.0.conv.weight"]).max() <= 1 / 3 and \
        np.abs(params["scan_conv.0.conv.weight"]).max() > 0.3
    assert 0.17 < np.abs(params["scan_gru.bias_hh_l0"]).max() <= 1 / np.sqrt(32)
    assert 0.1 < np.abs(params["head.0.bias"]).max() <= 1 / np.sqrt(48)


def test_the_same_weights_give_torchs_predictions_on_windows_and_on_frame_batches(data):
    torch = pytest.importorskip("torch")
    params = glad_jax.init_params(GladConfig(), 72, np.random.default_rng(1))
    net = _torch_net(params)
    val = data.split("validation")
    b = val.batch(np.arange(0, 600, 5))
    with torch.no_grad():
        expected = net(torch.from_numpy(b["scan"]), torch.from_numpy(b["driver"])).numpy()
    np.testing.assert_allclose(glad_jax.forward(params, GladConfig(), b["scan"], b["driver"]), expected, atol=1e-5)
    frames = gather(val, np.arange(100, 228))
    with torch.no_grad():
        expected = net.forward_frames(*(torch.from_numpy(v) for v in frames[:3])).numpy()
    got = glad_jax.forward_frames(params, GladConfig(), frames.frames, frames.windows, frames.driver)
    np.testing.assert_allclose(got, expected, atol=1e-5)
    assert np.abs(expected).max() > 1e-3  # not all zero


@pytest.mark.parametrize("run_length", [1, 8])
def test_the_loss_and_every_gradient_equal_torchs_on_a_batch(data, run_length):
    pytest.importorskip("torch")
    from lad.learn.backend_torch import batch_loss as torch_loss

    train = data.split("train")
    params = glad_jax.init_params(GladConfig(), 72, np.random.default_rng(2))
    net = _torch_net(params)  # eval: dropout off on both sides
    chunk = epoch_batches(np.arange(len(train)), np.random.default_rng(3), batch_size=32, run_length=run_length)[0]
    batch = gather(train, chunk)
    loss = torch_loss(net, batch)
    loss.backward()
    value, grads = jax.value_and_grad(glad_jax.batch_loss)(params, GladConfig(), batch.frames, batch.windows,
                                                           batch.driver, batch.target, batch.weight)
    assert float(value) == pytest.approx(float(loss.detach()), rel=1e-5)
    for name, p in net.named_parameters():
        np.testing.assert_allclose(grads[name], p.grad.numpy(), rtol=1e-4, atol=1e-6, err_msg=name)
    # Padded to the compiled shape, the loss and gradients are the batch's.
    padded = pad_batch(batch, 32, frame_capacity(32, run_length, 20) if run_length > 1 else 640)
    value2, grads2 = jax.value_and_grad(glad_jax.batch_loss)(params, GladConfig(), *padded)
    assert float(value2) == pytest.approx(float(value), rel=1e-6)
    for name in grads:
        np.testing.assert_allclose(grads2[name], grads[name], rtol=1e-5, atol=1e-8, err_msg=name)


def _loss_convolving_every_window(params, config, batch, dropout_key):
    """The objective as the training step computed it before frame batches were shared beyond the convolution:
    XLA's convolution of every window's T frames, the scan GRU's input gates per window step, autodiff through
    both GRUs' scans (a second implementation to compare with, written from torch's equations)."""
    scan = jnp.asarray(batch.frames)[jnp.asarray(batch.windows)]  # (B, T, K)
    b, t, k = scan.shape
    x = scan.reshape(b * t, 1, k)
    for i, (kernel, pool) in enumerate(zip(config.conv_kernels, config.pools, strict=True)):
        name, pad = f"scan_conv.{3 * i}.conv", kernel // 2
        x = jnp.concatenate([x[..., -pad:], x, x[..., :pad]], axis=-1)
        x = jax.lax.conv_general_dilated(x, params[f"{name}.weight"], (1,), "VALID",
                                         dimension_numbers=("NCH", "OIH", "NCH"))
        x = jax.nn.relu(x + params[f"{name}.bias"][None, :, None])
        n, c, length = x.shape
        x = x[..., :length // pool * pool].reshape(n, c, length // pool, pool).max(axis=-1)

    def gru(name, inputs):  # (B, T, n) -> (B, H)
        w_ih, w_hh = params[f"{name}.weight_ih_l0"], params[f"{name}.weight_hh_l0"]
        b_ih, b_hh, hidden = params[f"{name}.bias_ih_l0"], params[f"{name}.bias_hh_l0"], w_hh.shape[1]

        def step(h, x):
            gi, gh = x @ w_ih.T + b_ih, h @ w_hh.T + b_hh
            r = jax.nn.sigmoid(gi[:, :hidden] + gh[:, :hidden])
            z = jax.nn.sigmoid(gi[:, hidden:2 * hidden] + gh[:, hidden:2 * hidden])
            new = jnp.tanh(gi[:, 2 * hidden:] + r * gh[:, 2 * hidden:])
            return (1 - z) * new + z * h, None

        return jax.lax.scan(step, jnp.zeros((inputs.shape[0], hidden)), jnp.swapaxes(inputs, 0, 1))[0]

    merged = jnp.concatenate([gru("scan_gru", x.reshape(b, t, -1)), gru("driver_gru", batch.driver)], axis=-1)
    keys = jax.random.split(dropout_key, len(config.dense))
    for i in range(len(config.dense)):
        merged = jax.nn.relu(merged @ params[f"head.{3 * i}.weight"].T + params[f"head.{3 * i}.bias"])
        merged = jnp.where(jax.random.bernoulli(keys[i], 1.0 - config.dropout, merged.shape),
                           merged / (1.0 - config.dropout), 0.0)
    last = 3 * len(config.dense)
    prediction = (merged @ params[f"head.{last}.weight"].T + params[f"head.{last}.bias"])[:, 0]
    return jnp.sum(batch.weight * (prediction - batch.target) ** 2) / jnp.sum(batch.weight)


def _primitives(jaxpr) -> list:
    """Every equation of a jaxpr, those inside scans and custom rules included."""
    found = []
    for eqn in jaxpr.eqns:
        found.append(eqn)
        for value in eqn.params.values():
            inner = getattr(value, "jaxpr", value)
            if hasattr(inner, "eqns"):
                found += _primitives(inner)
    return found


@pytest.mark.parametrize("config", [GladConfig(), SMALL], ids=["glad", "small"])
def test_a_training_step_computes_each_frame_once_with_the_loss_and_gradients_of_every_window(data, config):
    # The training objective on a batch of 4 runs of 8 windows, with dropout (the same key gives both sides the
    # same masks): each distinct frame convolved, and its scan GRU input gates computed, once; the loss and
    # every gradient those of convolving every window's frames (relative 1e-5 on the loss, 1e-4 on gradients).
    train = data.split("train")
    params = {k: jnp.asarray(v) for k, v in glad_jax.init_params(config, 72, np.random.default_rng(5)).items()}
    chunk = epoch_batches(np.arange(len(train)), np.random.default_rng(6), batch_size=32, run_length=8)[1]
    batch = gather(train, chunk)
    key = jax.random.key(9)
    loss, grads = jax.value_and_grad(glad_jax.batch_loss)(params, config, *batch, key)
    expected, expected_grads = jax.value_and_grad(_loss_convolving_every_window)(params, config, batch, key)
    assert float(loss) == pytest.approx(float(expected), rel=1e-5)
    for name, grad in expected_grads.items():
        assert np.abs(grad).max() > 0, name
        np.testing.assert_allclose(grads[name], grad, rtol=1e-4, atol=1e-6, err_msg=name)
    # The mechanism: no convolution primitive, and the scan GRU's input product has one row per distinct frame
    # (the batch's 108 frames, not its 32 x 20 window steps).
    jaxpr = jax.make_jaxpr(lambda p: jax.value_and_grad(glad_jax.batch_loss)(p, config, *batch, key))(params)
    equations = _primitives(jaxpr.jaxpr)
    assert not [e for e in equations if e.primitive.name == "conv_general_dilated"]
    w_ih = params["scan_gru.weight_ih_l0"].shape
    products = [e for e in equations if e.primitive.name == "dot_general"
                and any(getattr(v.aval, "shape", None) in (w_ih, w_ih[::-1]) for v in e.invars)]
    assert products and all(v.aval.shape[0] == len(batch.frames) for e in products for v in e.invars
                            if v.aval.shape not in (w_ih, w_ih[::-1]))
    assert len(batch.frames) < batch.windows.size / 4


def test_two_adam_steps_with_weight_decay_equal_torchs():
    torch = pytest.importorskip("torch")
    rng = np.random.default_rng(4)
    params = glad_jax.init_params(SMALL, 72, rng)
    tensors = {k: torch.nn.Parameter(torch.from_numpy(v.copy())) for k, v in params.items()}
    optimiser = torch.optim.Adam(list(tensors.values()), lr=3e-3, weight_decay=0.01)
    state = glad_jax.adam_init(params)
    current = dict(params)
    for _ in range(2):
        grads = {k: rng.normal(size=v.shape).astype(np.float32) for k, v in params.items()}
        for k, t in tensors.items():
            t.grad = torch.from_numpy(grads[k].copy())
        optimiser.step()
        current, state = glad_jax.adam_update(current, grads, state, learning_rate=3e-3, weight_decay=0.01)
    for k, t in tensors.items():
        assert not np.allclose(t.detach().numpy(), params[k], atol=1e-4), k  # it moved
        np.testing.assert_allclose(current[k], t.detach().numpy(), rtol=1e-6, atol=1e-7, err_msg=k)


def test_early_stopping_keeps_the_best_epochs_weights(data):
    # No epoch after the first counts as better (min_delta), so epoch 1 is kept after 2 more.
    cfg = dataclasses.replace(JAX, max_epochs=5, patience=2, min_delta=1.0, max_train_samples=600)
    result = train_glad(data, None, model_config=SMALL, train_config=cfg)
    assert result.best_epoch == 1 and len(result.history) == 3
    kept = result.summary["splits"]["validation"]["model"]["weighted_mse"]
    assert kept == pytest.approx(result.history[0]["validation"], rel=1e-6)
    assert kept != pytest.approx(result.history[-1]["validation"], rel=1e-4)


def test_training_repeats_bit_for_bit_from_its_seed_and_differs_with_another(data):
    cfg = dataclasses.replace(JAX, max_epochs=1, max_train_samples=400, seed=5)
    a, b, c = (train_glad(data, None, model_config=SMALL, train_config=config, score_splits=False).params
               for config in (cfg, cfg, dataclasses.replace(cfg, seed=6)))
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not any(np.array_equal(a[k], c[k]) for k in a)


def test_sample_weights_steer_the_jax_training(data):
    cfg = dataclasses.replace(JAX, max_epochs=1, max_train_samples=400, seed=5)
    base = train_glad(data, None, model_config=SMALL, train_config=cfg, score_splits=False).params
    train = data.split("train")
    weights = np.where(np.arange(len(train.target)) % 2 == 0, train.weight, 0).astype(np.float32)
    other = train_glad(data, None, model_config=SMALL, train_config=cfg, weights=weights, score_splits=False).params
    assert not np.array_equal(base["head.3.weight"], other["head.3.weight"])


def test_multimodal_pretraining_lowers_its_reconstruction_loss_and_keeps_the_head(data):
    train = data.split("train")
    from lad.learn.multimodal import pretrain_multimodal_jax

    params = {k: jnp.asarray(v) for k, v in glad_jax.init_params(SMALL, 72, np.random.default_rng(0)).items()}
    trained, losses = pretrain_multimodal_jax(params, SMALL, train, epochs=3, seed=0, batch_size=32,
                                              samples=np.arange(0, len(train), 7))
    assert len(losses) == 3 and losses[-1] < losses[0]
    assert np.array_equal(trained["head.0.weight"], params["head.0.weight"])
    assert not np.array_equal(trained["scan_gru.weight_ih_l0"], params["scan_gru.weight_ih_l0"])


def test_a_jax_run_writes_its_weights_exports_onnx_and_predicts_what_jax_does(run, data):
    out, result = run
    params, meta = read_params(out)
    assert meta == {"epoch": result.best_epoch, "channels": 72, "window": 20}
    assert all(np.array_equal(params[k], result.params[k]) for k in params)
    assert result.summary["backend"] == "jax" and result.summary["jax_threads"] == "1"
    val = data.split("validation")
    b = val.batch(np.arange(0, 600, 3))
    got = onnx_model(out / "model.onnx").run([OUTPUT], {"scan": b["scan"], "driver": b["driver"]})[0]
    np.testing.assert_allclose(got, glad_jax.forward(params, SMALL, b["scan"], b["driver"]), atol=1e-5)
    np.testing.assert_allclose(predict(result.model, val, np.arange(0, 600, 3)), got, atol=1e-5)


def test_a_jax_trained_run_drives_a_lap_as_the_learned_assistant(run, tmp_path, capsys):
    out, _ = run
    assistant = LearnedAssistant.from_run(out)
    assert assistant.name == f"model:{out.name}"
    status = main(["drive", "--course", "test", "--laps", "1", "--max-lap-time", "5", "--assistant", f"model:{out}",
                   "--out", str(tmp_path / "drive")])
    assert status == 0, capsys.readouterr().err
    assert f"assistant model:{out.name}" in capsys.readouterr().out.replace("\n", "")
