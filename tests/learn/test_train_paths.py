"""The training path against the reference loop: the same loss and gradients on a batch (each frame convolved
once instead of once per window), the same predictions, every sample in exactly one batch; and `lad bench
train` run tiny, its JSON consistent."""

# ruff: noqa: E402
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

# without torch, skip before importing the modules that need it
torch = pytest.importorskip("torch", reason="the torch backend is an optional extra: pip install -e '.[torch]'")

from lad.apps.cli import main
from lad.learn.backend_torch import batch_loss, predict
from lad.learn.batches import epoch_batches, gather
from lad.learn.glad import GladNet
from lad.learn.glad_config import GladConfig
from lad.learn.inputs import load_training_data
from lad.learn.reference import reference_loss, reference_predict, train_reference
from lad.learn.train import TrainConfig, train_glad, train_samples

SMALL = GladConfig(conv_filters=(8, 16, 16), conv_kernels=(9, 5, 3), scan_hidden=24, driver_hidden=8, dense=(32,),
                   dropout=0.1)


@pytest.fixture(scope="module")
def data(small_dataset):
    return load_training_data(small_dataset)


def _loss_and_gradients(model: GladNet, loss_of) -> tuple[float, dict[str, torch.Tensor]]:
    model.zero_grad()
    torch.manual_seed(7)  # the same dropout masks on both paths: the head draws them in the same order
    loss = loss_of()
    loss.backward()
    return float(loss.detach()), {name: p.grad.clone() for name, p in model.named_parameters()}


@pytest.mark.parametrize("run_length", [1, 8, 32])
def test_the_training_loss_and_gradients_equal_the_reference_loops_on_a_batch(data, run_length):
    train = data.split("train")
    torch.manual_seed(0)
    model = GladNet(GladConfig(), channels=data.channels).train()
    # A training batch as train_glad draws it: runs of consecutive windows, some near an episode's start
    # (padded with its first frame), from a random epoch order.
    chunk = epoch_batches(np.arange(len(train)), np.random.default_rng(3), batch_size=128,
                          run_length=run_length)[0]
    batch = gather(train, chunk)
    if run_length > 1:
        assert len(batch.frames) < batch.windows.size / 4  # the frames are shared, not copied per window
    new_loss, new_grads = _loss_and_gradients(model, lambda: batch_loss(model, batch))
    ref_loss, ref_grads = _loss_and_gradients(model, lambda: reference_loss(model, train, chunk))
    assert new_loss == pytest.approx(ref_loss, rel=1e-5)
    for name, grad in ref_grads.items():
        torch.testing.assert_close(new_grads[name], grad, rtol=1e-4, atol=1e-6, msg=name)


def test_the_loss_on_the_first_windows_of_an_episode_equals_the_reference_loops(data):
    train = data.split("train")
    torch.manual_seed(1)
    model = GladNet(GladConfig(), channels=data.channels).eval()
    first = np.flatnonzero(np.r_[True, np.diff(train.episode[train.last]) != 0])
    chunk = np.concatenate([np.arange(start, start + 25) for start in first])  # every frame-0 padding case
    batch = gather(train, chunk)
    new_loss, new_grads = _loss_and_gradients(model, lambda: batch_loss(model, batch))
    ref_loss, ref_grads = _loss_and_gradients(model, lambda: reference_loss(model, train, chunk))
    assert new_loss == pytest.approx(ref_loss, rel=1e-5)
    for name, grad in ref_grads.items():
        torch.testing.assert_close(new_grads[name], grad, rtol=1e-4, atol=1e-6, msg=name)


def test_predictions_equal_the_reference_loops_on_every_validation_window(data):
    val = data.split("validation")
    torch.manual_seed(2)
    model = GladNet(GladConfig(), channels=data.channels)
    np.testing.assert_allclose(predict(model, val, batch=100), reference_predict(model, val), atol=1e-6)


def test_train_glad_with_the_theses_batches_gives_the_reference_loops_weights(data):
    # Batches of 32 independent windows at the thesis' step: the same order, dropout masks and steps as the
    # reference loop, so the same weights after an epoch (to float summation order).
    cfg = TrainConfig(backend="torch", batch_size=32, run_length=1, learning_rate=1e-3, max_epochs=1, patience=1,
                      seed=4, max_train_samples=320)
    new = train_glad(data, None, model_config=SMALL, train_config=cfg, score_splits=False)
    reference, validation = train_reference(data, model_config=SMALL, epochs=1, seed=4,
                                            samples=train_samples(len(data.split("train")), 320))
    for name, value in reference.state_dict().items():
        torch.testing.assert_close(new.model.state_dict()[name], value, rtol=1e-4, atol=2e-6, msg=name)
    assert new.history[0]["validation"] == pytest.approx(validation[0], rel=1e-4)


def test_the_learning_rate_is_given_for_a_batch_of_32_and_scaled_with_the_batch():
    assert TrainConfig(learning_rate=1e-3, batch_size=32).step_size == pytest.approx(1e-3)
    assert TrainConfig(learning_rate=1e-3, batch_size=128).step_size == pytest.approx(4e-3)


def test_an_epoch_holds_every_sample_once_in_runs_of_consecutive_samples():
    samples = np.arange(3, 1000, 2)  # a subset, as max_train_samples takes
    batches = epoch_batches(samples, np.random.default_rng(0), batch_size=96, run_length=32)
    assert sorted(np.concatenate(batches).tolist()) == samples.tolist()
    assert all(len(b) <= 96 for b in batches)
    # Each batch is at most 3 runs: at most 3 stretches of consecutive samples (adjacent runs may join).
    assert all(len(np.flatnonzero(np.diff(b) != 2)) <= 2 for b in batches)
    other = epoch_batches(samples, np.random.default_rng(1), batch_size=96, run_length=32)
    assert [b.tolist() for b in batches] != [b.tolist() for b in other]  # the order and the cuts follow the rng


def test_lad_bench_train_refuses_an_against_directory_without_lad(small_dataset, tmp_path):
    from lad.core.errors import InputError
    from lad.learn.train_bench import bench_train

    with pytest.raises(InputError, match="--against"):
        bench_train(small_dataset, epochs=1, seeds=1, against=tmp_path)


def test_lad_bench_train_run_tiny_reports_consistent_json(small_dataset, tmp_path, capsys):
    import lad

    record = tmp_path / "benchmarks.md"
    record.write_text("# Benchmarks\n\nkept\n")
    source = str(Path(lad.__file__).resolve().parents[1])  # this checkout's src, as "another" checkout
    assert main(["bench", "train", "--dataset", str(small_dataset), "--epochs", "2", "--seeds", "2",
                 "--workers", "2", "--max-train-samples", "300", "--batch-size", "32", "--json",
                 "--against", source, "--record", str(record)]) in (0, None)
    result = json.loads(capsys.readouterr().out)
    assert result["dataset"]["train_samples"] == 300 and not result["dataset"]["recorded"]
    assert result["paths"] == ["reference", "torch", "jax", "against"]
    # The against path's workers imported lad from that directory, and it is compared with this code's jax.
    assert result["against"]["source"] == source and result["against"]["lad"] == [str(Path(lad.__file__).resolve())]
    for kind in ("one_model", "sweep"):
        assert result["speedup"]["jax_vs_against"][kind] == pytest.approx(
            result["jax"][kind]["samples_per_s"] / result["against"][kind]["samples_per_s"])
    # The same code, data, seeds and batches: the same validation losses.
    assert result["against"]["sweep"]["validation"] == pytest.approx(result["jax"]["sweep"]["validation"], rel=1e-6)
    for path in result["paths"]:
        for kind, models in (("one_model", 1), ("sweep", 2)):
            entry = result[path][kind]
            assert entry["models"] == models == len(entry["validation"])
            assert entry["samples_per_s"] == pytest.approx(300 * 2 * models / entry["seconds"], rel=1e-2)
            assert all(np.isfinite(entry["validation"])) and entry["peak_rss_mb"] > 50
            curves = entry["validation_curves"]
            assert [len(c) for c in curves] == [2] * models  # every epoch scored
            assert entry["validation"] == [c[-1] for c in curves]
            assert entry["validation_best"] == [min(c) for c in curves]
    reference = result["reference"]["sweep"]
    for path in ("torch", "jax"):  # the loss rule: within the reference's mean + 1 sd of the best losses
        bound = reference["validation_best_mean"] + reference["validation_best_sd"]
        assert result["learns_as_well"][path] == (result[path]["sweep"]["validation_best_mean"] <= bound)
    assert result["reference"]["batch_size"] == 32 and result["jax"]["run_length"] > 1
    assert result["torch"]["batch_size"] == result["jax"]["batch_size"] == 32
    # Same seeds, data and batches: the two backends learn alike (not bit for bit: other initial draws).
    assert result["jax"]["sweep"]["validation_mean"] == pytest.approx(result["torch"]["sweep"]["validation_mean"],
                                                                      rel=0.5)
    for path in ("torch", "jax"):
        for kind in ("one_model", "sweep"):
            assert result["speedup"][path][kind] == pytest.approx(
                result[path][kind]["samples_per_s"] / result["reference"][kind]["samples_per_s"])
    text = record.read_text()
    assert "kept" in text and "<!-- bench:train:begin -->" in text and "10-seed" not in text and "2-seed" in text
    assert "jax training path" in text and "peak memory" in text and "best validation loss over 2 epoch(s)" in text
