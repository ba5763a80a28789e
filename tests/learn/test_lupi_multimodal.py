"""The thesis' two negative results, as options of ``lad train``: LUPI importance weights, and multimodal-
autoencoder pre-training."""

# ruff: noqa: E402
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

# without torch, skip before importing the modules that need it
torch = pytest.importorskip("torch", reason="the torch backend is an optional extra: pip install -e '.[torch]'")

from lad.apps.cli import main
from lad.data.dataset import LadDataset
from lad.learn.glad import GladNet
from lad.learn.inputs import load_training_data
from lad.learn.lupi import attach_column, lupi_weights_for
from lad.learn.multimodal import pretrain_multimodal
from lad.learn.train import driver_baseline, summarise

from .test_glad import SMALL


def test_lupi_weights_relax_samples_where_the_assistant_disagrees_with_the_privileged_signal(small_dataset, tmp_path,
                                                                                             capsys):
    root = shutil.copytree(small_dataset, tmp_path / "ds")
    target = LadDataset(root).column("action")[:, 0]
    disagree = np.arange(len(target)) % 2 == 1
    attach_column(root, "privileged.angular", np.where(disagree, target + 0.5, target))
    data = load_training_data(root)
    weights = lupi_weights_for(data, "privileged.angular", scale=0.2)
    frame_weight = data.split("train").weight
    np.testing.assert_allclose(weights[~disagree], frame_weight[~disagree], rtol=1e-6)
    assert (weights[disagree] < 0.01 * frame_weight[disagree]).all()
    run = tmp_path / "run"
    assert main(["train", str(root), "--lupi", "privileged.angular", "--epochs", "1", "--max-train-samples", "200",
                 "--out", str(run)]) == 0
    assert json.loads((run / "summary.json").read_text())["weighting"] == "lupi"
    capsys.readouterr()
    assert main(["train", str(root), "--lupi", "observation.optimal", "--out", str(tmp_path / "no")]) == 2
    assert "privileged" in capsys.readouterr().err


def test_lupi_reads_the_recorded_optimal_command_and_a_perfect_assistant_keeps_every_weight(small_dataset):
    """The small dataset's target is the simulated (perfect) assistant's angular stick, which is the driver's
    intended one: LUPI's agreement weights change nothing there — the effect needs an imperfect assistant."""
    data = load_training_data(small_dataset)
    weights = lupi_weights_for(data, "privileged.intended", scale=0.2)
    np.testing.assert_allclose(weights, data.split("train").weight, rtol=1e-6)
    # Runs are scored against the optimal stick too: the perfect assistant's target is exactly it.
    summary = summarise(None, data, None, predictor=driver_baseline)
    optimal = summary["splits"]["validation"]["optimal"]
    assert optimal["target_help_mse"] == 0.0
    assert optimal["model_help_mse"] == optimal["driver_input_help_mse"] > 0.01


def test_multimodal_pretraining_learns_to_reconstruct_and_initialises_the_input_paths(small_dataset, tmp_path):
    data = load_training_data(small_dataset)
    torch.manual_seed(0)
    net = GladNet(SMALL, channels=data.channels)
    before = {k: v.clone() for k, v in net.state_dict().items()}
    losses = pretrain_multimodal(net, data.split("train"), epochs=3, seed=0, batch_size=64,
                                 samples=np.arange(0, 3000, 4))
    assert losses[-1] < losses[0]
    after = net.state_dict()
    assert not torch.equal(before["driver_gru.weight_hh_l0"], after["driver_gru.weight_hh_l0"])
    assert torch.equal(before["head.0.weight"], after["head.0.weight"])  # only the input paths pre-train
    run = tmp_path / "run"
    assert main(["train", str(small_dataset), "--pretrain-epochs", "1", "--epochs", "1", "--max-train-samples",
                 "200", "--out", str(run)]) == 0
    assert len(json.loads((run / "summary.json").read_text())["pretrain_losses"]) == 1
