"""GLAD and its training: it beats the driver's own input on the validation course, it is repeatable, its run
directory holds what a user needs, and bad datasets fail before any training."""

# ruff: noqa: E402
from __future__ import annotations

import json
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

# without torch, skip before importing the modules that need it
torch = pytest.importorskip("torch", reason="the torch backend is an optional extra: pip install -e '.[torch]'")

from lad.apps.cli import main
from lad.core.errors import ConfigError, DatasetError
from lad.learn.glad import GladNet
from lad.learn.glad_config import GladConfig, param_shapes
from lad.learn.inputs import load_training_data
from lad.learn.run import read_config, read_params
from lad.learn.train import TrainConfig, train_glad

SMALL = GladConfig(conv_filters=(8, 16, 16), conv_kernels=(9, 5, 3), scan_hidden=24, driver_hidden=8, dense=(32,),
                   dropout=0.1)


@pytest.fixture(scope="module")
def data(small_dataset):
    return load_training_data(small_dataset)


@pytest.fixture(scope="module")
def trained(data, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "glad"
    result = train_glad(data, out, model_config=SMALL, train_config=TrainConfig(max_epochs=6, patience=2, seed=0))
    return out, result


def test_glad_beats_the_drivers_own_angular_input_on_the_validation_course(trained):
    _, result = trained
    val = result.summary["splits"]["validation"]
    assert val["model"]["weighted_mse"] < 0.8 * val["driver_input"]["weighted_mse"], val
    assert val["model"]["help_mse"] < val["driver_input"]["help_mse"], val


def test_the_run_directory_holds_config_losses_checkpoint_and_model(trained):
    out, result = trained
    rows = (out / "losses.csv").read_text().strip().splitlines()
    assert rows[0] == "epoch,train,validation" and len(rows) == 1 + len(result.history)
    assert (out / "losses.png").stat().st_size > 1000
    assert result.best_epoch + 2 >= len(result.history)  # stopped after at most `patience` worse epochs
    config = read_config(out)
    assert config["model"] == "glad" and config["glad"]["conv_filters"] == [8, 16, 16]
    params, meta = read_params(out)  # model.npz, whichever backend trained
    assert meta["epoch"] == result.best_epoch and params.keys() == param_shapes(SMALL, 72).keys()
    if result.summary["backend"] == "torch":
        checkpoint = torch.load(out / "checkpoint.pt", weights_only=False)
        assert checkpoint["epoch"] == result.best_epoch
    summary = json.loads((out / "summary.json").read_text())
    assert summary["best_epoch"] == result.best_epoch and summary["window"] == 20


def test_training_is_repeatable_from_its_seed(data):
    cfg = TrainConfig(max_epochs=1, max_train_samples=256, seed=5)
    other = TrainConfig(max_epochs=1, max_train_samples=256, seed=6)
    a, b, c = (train_glad(data, None, model_config=SMALL, train_config=config, score_splits=False).params
               for config in (cfg, cfg, other))
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not all(np.array_equal(a[k], c[k]) for k in a)


def test_the_scan_convolutions_wrap_around_a_360_degree_scan():
    torch.manual_seed(0)
    net = GladNet(GladConfig(), channels=72).scan_conv.eval()
    x = torch.rand(3, 1, 72)
    # The pools take 18 channels to one position: rotating the scan by 18 channels rotates the output by one.
    np.testing.assert_allclose(net(torch.roll(x, 18, dims=-1)).detach(), torch.roll(net(x), 1, dims=-1).detach(),
                               atol=1e-6)
    assert net(x).shape == (3, GladConfig().conv_filters[-1], 4)


def test_the_config_rejects_pools_that_do_not_reach_four_positions():
    with pytest.raises(ConfigError, match="pools"):
        GladNet(GladConfig(pools=(2, 2, 2)), channels=72)
    with pytest.raises(ConfigError, match="odd"):
        GladConfig(conv_kernels=(8, 5, 3))


def _copy(src, dst, edit_table=None, edit_info=None, edit_episodes=None):
    shutil.copytree(src, dst)
    if edit_table is not None:
        path = dst / "data/chunk-000/file-000.parquet"
        pq.write_table(edit_table(pq.read_table(path)), path)
    if edit_info is not None:
        info = json.loads((dst / "meta/info.json").read_text())
        edit_info(info)
        (dst / "meta/info.json").write_text(json.dumps(info))
    if edit_episodes is not None:
        path = dst / "meta/episodes/chunk-000/file-000.parquet"
        pq.write_table(pa.Table.from_pylist(edit_episodes(pq.read_table(path).to_pylist())), path)
    return dst


def _nan_targets(table):
    values = table.column("action").combine_chunks().flatten().to_numpy().copy()
    values[10] = np.nan
    return table.set_column(table.column_names.index("action"), "action",
                            pa.FixedSizeListArray.from_arrays(pa.array(values), 1))


def _narrow_scan(table):
    scan = table.column("observation.scan").combine_chunks()
    values = scan.flatten().to_numpy().reshape(len(scan), -1)[:, :36].reshape(-1)
    return table.set_column(table.column_names.index("observation.scan"), "observation.scan",
                            pa.FixedSizeListArray.from_arrays(pa.array(values), 36))


BAD = {
    "missing feature": (dict(edit_table=lambda t: t.drop(["observation.driver"])), "lacks the feature"),
    "wrong shape": (dict(edit_table=_narrow_scan), "has shape"),
    "NaN target": (dict(edit_table=_nan_targets), "NaN or infinite"),
    "empty validation split": (dict(edit_episodes=lambda eps: [{**e, "split": "train"} for e in eps]),
                               "validation split is empty"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_dataset_fails_before_training_with_a_one_line_error(case, small_dataset, tmp_path, capsys):
    edits, message = BAD[case]
    bad = _copy(small_dataset, tmp_path / "bad", **edits)
    with pytest.raises(DatasetError, match=message):
        load_training_data(bad)
    assert main(["train", str(bad), "--model", "glad", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and message in err and "\n" not in err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("config", [GladConfig(), GladConfig(conv_filters=(4, 6), conv_kernels=(7, 3), pools=(6, 3),
                                                            dense=(16,), scan_hidden=8, driver_hidden=4)])
def test_param_shapes_are_the_torch_networks_state_dict(config):
    from lad.learn.glad_config import param_shapes

    net = GladNet(config, channels=72)
    assert param_shapes(config, 72) == {name: tuple(t.shape) for name, t in net.state_dict().items()}
