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


def _ard_problem(n: int, d: int):
    rng = np.random.default_rng(7)
    x = rng.normal(size=(n, d))
    return x, np.sin(x[:, 0]) + 0.3 * x[:, 1] - 0.2 * x[:, 2] ** 2 + 0.1 * rng.normal(size=n), rng


@pytest.mark.parametrize("length_scales", ["one per input", "one for all"])
def test_the_ard_gp_has_scikit_learns_marginal_likelihood_and_gradient(length_scales):
    """The contracted gradient (lad.learn.gaussian_process) against scikit-learn's own, which builds dK/dθ as an
    (n, n, d) array: equal to rounding (relative 1e-9) at hyperparameters away from the start."""
    from sklearn.gaussian_process import GaussianProcessRegressor, kernels

    from lad.learn.gaussian_process import ArdMaternGP

    x, y, rng = _ard_problem(60, 9)
    length = np.ones(9) if length_scales == "one per input" else 1.0
    kernel = kernels.ConstantKernel(0.1) * kernels.Matern(length, nu=1.5) + kernels.WhiteKernel(0.1)
    reference = GaussianProcessRegressor(kernel=kernel, normalize_y=True, optimizer=None).fit(x, y)
    contracted = ArdMaternGP(kernel=kernel, normalize_y=True, optimizer=None).fit(x, y)
    for _ in range(4):
        theta = reference.kernel_.theta + rng.normal(scale=0.7, size=reference.kernel_.theta.shape)
        value, gradient = reference.log_marginal_likelihood(theta, eval_gradient=True)
        got_value, got_gradient = contracted.log_marginal_likelihood(theta, eval_gradient=True)
        assert got_value == pytest.approx(value, rel=1e-9)
        np.testing.assert_allclose(got_gradient, gradient, rtol=1e-9, atol=1e-9 * np.abs(gradient).max())
    with pytest.raises(ValueError, match="Matern"):
        ArdMaternGP(kernel=kernels.RBF(np.ones(9)) + kernels.WhiteKernel(0.1), normalize_y=True).fit(x, y)


def test_table_4_2s_ard_gp_fits_the_same_model_as_scikit_learns_without_its_gradient_array():
    """gp-matern32-ard as table 4.2 fits it (make_regressor: bounded L-BFGS from the same start): the same
    hyperparameters (relative 1e-6) and predictions (1e-6) as scikit-learn's regressor with the same settings,
    with a peak of far less memory than the (n, n, d) gradient array scikit-learn builds (here 15 MB)."""
    import tracemalloc

    from sklearn.gaussian_process import GaussianProcessRegressor

    from lad.learn.baselines import make_regressor

    x, y, _ = _ard_problem(80, 300)
    fitted = make_regressor("gp-matern32-ard", {}, n_features=300, seed=0)
    reference = GaussianProcessRegressor(**fitted.get_params(deep=False))
    tracemalloc.start()
    fitted.fit(x, y)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    reference.fit(x, y)
    assert peak < 5e6, f"{peak / 1e6:.0f} MB"
    np.testing.assert_allclose(fitted.kernel_.theta, reference.kernel_.theta, rtol=1e-6, atol=1e-6)
    x_new = np.random.default_rng(8).normal(size=(50, 300))
    np.testing.assert_allclose(fitted.predict(x_new), reference.predict(x_new), rtol=1e-6, atol=1e-6)
