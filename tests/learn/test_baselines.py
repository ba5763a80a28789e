"""The chapter-4 baselines: every reducer × model trains and predicts with the same command and weights; the
reducers do what their names say; the cross-validated search finds and keeps hyperparameters."""

from __future__ import annotations

import numpy as np
import pytest

from lad.apps.cli import main
from lad.core.errors import ConfigError
from lad.learn.baselines import MODELS, BaselineConfig, train_baseline
from lad.learn.inputs import load_training_data, weighted_mse
from lad.learn.reducers import make_reducer
from lad.learn.run import read_config

REDUCERS = ("full", "none", "subsample-16", "valid-average-8", "pca-90", "autoencoder-4")


@pytest.fixture(scope="module")
def data(small_dataset):
    return load_training_data(small_dataset)


@pytest.mark.parametrize("reducer", REDUCERS)
@pytest.mark.parametrize("model", MODELS)
def test_every_reducer_and_model_trains_and_predicts(data, model, reducer):
    config = BaselineConfig(model=model, reducer=reducer, max_train_samples=160, max_kernel_points=120)
    result = train_baseline(data, None, config)
    train = data.split("train")
    samples = np.unique(np.linspace(0, len(train) - 1, 160).round().astype(np.int64))
    prediction = result.model.predict(train, samples)
    assert prediction.shape == (160,) and np.isfinite(prediction).all()
    last = train.last[samples]
    y, w = train.target[last], train.weight[last]
    constant = weighted_mse(np.full_like(y, np.average(y, weights=w)), y, w)
    assert weighted_mse(prediction, y, w) <= 1.05 * constant  # at least as good as the weighted mean
    val = data.split("validation")
    assert np.isfinite(result.model.predict(val)).all()
    assert set(result.summary["splits"]) == {"train", "validation", "test"}


def test_reducers_keep_what_their_names_say(data):
    scan = data.split("train").scan[:500]
    sub = make_reducer("subsample-4", 72).fit(scan)
    np.testing.assert_array_equal(sub.transform(scan), scan[:, [0, 18, 36, 54]])
    avg = make_reducer("valid-average-72", 72).fit(scan)
    np.testing.assert_allclose(avg.transform(scan), scan)  # groups of one channel: the scan itself
    two = make_reducer("valid-average-2", 72).fit(scan).transform(scan)
    front = np.roll(scan, 18, axis=1)[:, :36]
    expected = np.where((front > 0).any(1), front.sum(1) / np.maximum((front > 0).sum(1), 1), 0)
    np.testing.assert_allclose(two[:, 0], expected, rtol=1e-5)
    pca50, pca99 = (make_reducer(f"pca-{p}", 72).fit(scan) for p in (50, 99))
    assert pca50.pca.explained_variance_ratio_.sum() >= 0.5
    assert pca50.transform(scan).shape[1] < pca99.transform(scan).shape[1]
    assert make_reducer("none", 72).fit(scan).transform(scan).shape == (500, 0)
    with pytest.raises(ConfigError, match="--channels 720"):
        make_reducer("subsample-256", 72)
    with pytest.raises(ConfigError, match="pca-90"):
        make_reducer("wavelet-3", 72)


def test_the_autoencoder_learns_a_code_that_reconstructs_unseen_scans(data):
    """With its 30 epochs on this small dataset the code is close to constant (the reconstruction is the mean
    scan, as with the torch implementation it replaces); given 300 it keeps more than the mean scan."""
    train, unseen = data.split("train").scan, data.split("validation").scan
    autoencoder = make_reducer("autoencoder-4", 72, seed=0).fit(train)
    code = autoencoder.transform(unseen)
    assert code.shape == (len(unseen), 4) and code.dtype == np.float32 and ((code > 0) & (code < 1)).all()
    assert autoencoder.losses[-1] < 0.2 * autoencoder.losses[0]
    untrained, longer = make_reducer("autoencoder-4", 72, seed=0), make_reducer("autoencoder-4", 72, seed=0)
    untrained.epochs, longer.epochs = 0, 300
    untrained.fit(train), longer.fit(train)
    error = {name: float(np.mean((ae.reconstruct(unseen) - unseen) ** 2))
             for name, ae in (("30 epochs", autoencoder), ("untrained", untrained), ("300 epochs", longer))}
    mean_scan = float(np.mean((train.mean(axis=0) - unseen) ** 2))
    assert error["30 epochs"] < 0.2 * error["untrained"], error
    assert error["300 epochs"] < 0.95 * mean_scan, (error, mean_scan)
    np.testing.assert_array_equal(make_reducer("autoencoder-4", 72, seed=0).fit(train).transform(unseen), code)
    assert not np.array_equal(make_reducer("autoencoder-4", 72, seed=1).fit(train).transform(unseen), code)


def test_memory_feeds_a_flattened_window(data):
    result = train_baseline(data, None, BaselineConfig(model="ridge", reducer="subsample-4", memory=5,
                                                      max_train_samples=200))
    assert result.model.features(data.split("train"), np.arange(3)).shape == (3, 5 * (4 + 2))


def test_cross_validated_search_chooses_and_records_hyperparameters(data, tmp_path):
    config = BaselineConfig(model="gradient-boosting", reducer="pca-75", search_trials=3, folds=3,
                            max_train_samples=300)
    result = train_baseline(data, tmp_path / "gb", config)
    assert set(result.summary["params"]) == {"max_iter", "min_samples_leaf", "learning_rate"}
    assert np.isfinite(result.summary["cv_loss"])
    saved = read_config(tmp_path / "gb")["baseline"]
    assert saved["params"] == result.summary["params"]  # `lad train --config` refits the same model


def test_lad_train_runs_any_reducer_and_model(small_dataset, tmp_path, capsys):
    out = tmp_path / "rf"
    assert main(["train", str(small_dataset), "--model", "random-forest", "--reducer", "autoencoder-16",
                 "--max-train-samples", "300", "--out", str(out)]) == 0
    assert (out / "model.pkl").exists() and read_config(out)["baseline"]["reducer"] == "autoencoder-16"
    capsys.readouterr()
    assert main(["train", str(small_dataset), "--model", "svm", "--out", str(tmp_path / "x")]) == 2
    assert "gradient-boosting" in capsys.readouterr().err
