"""The chapter-4 baselines (§4.2.3, table 4.2): scikit-learn regressors on reduced scans and the driver's stick.

A baseline is a reducer (:mod:`lad.learn.reducers`) and a regressor. Its input for a sample is the reduced
scan and the driver's ``[linear, angular]`` of the last ``memory`` frames, flattened (memory 1: the last frame,
memoryless as in chapter 4), standardised with the training split's mean and std. Every regressor is fitted
with the dataset's sample weights (help : no help = 10 : 1).

Models:

======================== =====================================================================
``linear``               ordinary least squares
``lasso`` ``ridge``      regularisation strength by 5-fold cross-validation
``elastic-net``          strength and L1 ratio by 5-fold cross-validation
``gp-se``                GP, squared-exponential kernel (+ white noise), hyperparameters by
                         maximum marginal likelihood
``gp-matern32``          GP, Matérn 3/2
``gp-matern32-ard``      GP, Matérn 3/2 with one length scale per input (ARD); its likelihood
                         gradient contracted in closed form (:mod:`lad.learn.gaussian_process`)
``svr-linear`` ...       SVR with a linear, Gaussian (``svr-rbf``) or polynomial (``svr-poly``) kernel
``random-forest``        bootstrap trees with random feature subsets
``gradient-boosting``    histogram gradient-boosted shallow trees
======================== =====================================================================

**The cap on kernel methods.** Exact GPs cost O(n³) and kernel SVRs about O(n²): they fit on at most
``max_kernel_points`` training samples (default 1,500), drawn without replacement with probability proportional
to their sample weights (so help samples stay over-represented, as the weights ask), from the run's seed.

**Hyperparameter search.** ``search_trials > 0`` searches each model's space (box constraint, insensitive band,
kernel scale and degree for SVRs; trees and leaf size — and the learning rate for boosting — for the
ensembles; ...) by Bayesian optimisation (Optuna's TPE) of the sample-weighted MSE of 5-fold cross-validation,
folds by episode so no lap is in both halves; then refits on all training samples with the best values.
"""

from __future__ import annotations

import dataclasses
import functools
import pickle
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lad.core.errors import ConfigError
from lad.learn.inputs import SplitData, TrainingData, weighted_mse
from lad.learn.reducers import make_reducer
from lad.learn.run import PICKLE, write_config, write_summary

GP_MAX_ITER = 50  # L-BFGS iterations of a GP's hyperparameter fit
KERNEL_MODELS = ("gp-se", "gp-matern32", "gp-matern32-ard", "svr-linear", "svr-rbf", "svr-poly")
MODELS = ("linear", "lasso", "ridge", "elastic-net", "gp-se", "gp-matern32", "gp-matern32-ard", "svr-linear",
          "svr-rbf", "svr-poly", "random-forest", "gradient-boosting")
REDUCERS = ("full", "none", "subsample-N", "valid-average-N", "pca-P", "autoencoder-N")


@dataclass(frozen=True, kw_only=True)
class BaselineConfig:
    """A baseline's reducer, regressor and fitting.

    Args:
        model: one of :data:`MODELS`.
        reducer: a reducer name (:mod:`lad.learn.reducers`).
        memory: frames of the window fed to the regressor, flattened (1: the last frame).
        params: the regressor's hyperparameters (scikit-learn names), overriding the defaults.
        search_trials: trials of cross-validated Bayesian search (0: the defaults or ``params``).
        folds: folds of that cross-validation.
        max_kernel_points: the cap on GP and SVR training samples (see the module docstring).
        max_train_samples: use at most this many training samples, evenly spaced (0: all).
        seed: the reducer's, the regressor's, the cap's and the search's seed.
    """

    model: str = "ridge"
    reducer: str = "full"
    memory: int = 1
    params: dict = field(default_factory=dict)
    search_trials: int = 0
    folds: int = 5
    max_kernel_points: int = 1500
    max_train_samples: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ConfigError("BaselineConfig", "model", self.model, "one of " + ", ".join(MODELS))
        for name in ("memory", "folds", "max_kernel_points"):
            if getattr(self, name) < 1:
                raise ConfigError("BaselineConfig", name, getattr(self, name), "a positive integer")
        for name in ("search_trials", "max_train_samples"):
            if getattr(self, name) < 0:
                raise ConfigError("BaselineConfig", name, getattr(self, name), "a non-negative integer")


def make_regressor(model: str, params: dict, *, n_features: int, seed: int):
    """A scikit-learn regressor with the defaults of this module, overridden by ``params``."""
    from sklearn import gaussian_process as gp
    from sklearn import linear_model as lm
    from sklearn.ensemble import HistGradientBoostingRegressor, RandomForestRegressor
    from sklearn.svm import SVR

    from lad.learn.gaussian_process import ArdMaternGP

    p = dict(params)
    if model == "linear":
        return lm.LinearRegression(**p)
    if model == "lasso":
        return lm.LassoCV(**{"cv": 5, "max_iter": 5000, "random_state": seed, **p})
    if model == "ridge":
        return lm.RidgeCV(**{"alphas": np.logspace(-3, 3, 13), **p})
    if model == "elastic-net":
        return lm.ElasticNetCV(**{"cv": 5, "l1_ratio": [0.1, 0.5, 0.9], "max_iter": 5000,
                                  "random_state": seed, **p})
    if model.startswith("gp-"):
        length = np.ones(max(n_features, 1)) if model == "gp-matern32-ard" else 1.0
        shape = gp.kernels.RBF(length) if model == "gp-se" else gp.kernels.Matern(length, nu=1.5)
        noise = p.pop("noise_level", 0.1)
        kernel = gp.kernels.ConstantKernel(0.1) * shape + gp.kernels.WhiteKernel(noise)
        # The ARD GP's marginal-likelihood gradient is contracted in closed form (lad.learn.gaussian_process):
        # scikit-learn's builds an (n, n, d) array at every optimiser step. The same GP, objective and optimiser.
        regressor = ArdMaternGP if model == "gp-matern32-ard" else gp.GaussianProcessRegressor
        return regressor(**{"kernel": kernel, "normalize_y": True, "n_restarts_optimizer": 0,
                            "optimizer": functools.partial(_lbfgs, max_iter=GP_MAX_ITER), "random_state": seed, **p})
    if model.startswith("svr-"):
        kernel = {"svr-linear": "linear", "svr-rbf": "rbf", "svr-poly": "poly"}[model]
        # coef0 = 1: the polynomial kernel (1 + γ x·y)^d, as the thesis' (MATLAB's); scikit-learn's default 0
        # leaves only the terms of degree d (no linear ones), which fitted no better than the mean on 4-input codes.
        return SVR(**{"kernel": kernel, "C": 1.0, "epsilon": 0.05, "degree": 2, "gamma": "scale", "coef0": 1.0,
                      "max_iter": 200_000, **p})
    if model == "random-forest":
        return RandomForestRegressor(**{"n_estimators": 100, "min_samples_leaf": 5, "max_features": 0.5,
                                        "n_jobs": 1, "random_state": seed, **p})
    return HistGradientBoostingRegressor(**{"max_iter": 200, "learning_rate": 0.05, "min_samples_leaf": 20,
                                            "max_depth": 4, "random_state": seed, **p})


def _lbfgs(objective, initial_theta, bounds, *, max_iter: int):
    """Marginal-likelihood maximisation with a bounded number of L-BFGS iterations (ARD has one length scale
    per input: an unbounded search can take minutes for little gain)."""
    from scipy.optimize import minimize

    result = minimize(objective, initial_theta, method="L-BFGS-B", jac=True, bounds=bounds,
                      options={"maxiter": max_iter})
    return result.x, result.fun


def search_space(model: str, trial) -> dict:
    """A trial's hyperparameters for ``model`` (the chapter-4 search space)."""
    if model.startswith("svr-"):
        params = {"C": trial.suggest_float("C", 1e-2, 1e2, log=True),
                  "epsilon": trial.suggest_float("epsilon", 1e-3, 0.3, log=True)}
        if model != "svr-linear":
            params["gamma"] = trial.suggest_float("gamma", 1e-4, 1.0, log=True)
        if model == "svr-poly":
            params["degree"] = trial.suggest_int("degree", 2, 4)
        return params
    if model == "random-forest":
        return {"n_estimators": trial.suggest_int("n_estimators", 20, 300, log=True),
                "min_samples_leaf": trial.suggest_int("min_samples_leaf", 1, 50, log=True)}
    if model == "gradient-boosting":
        return {"max_iter": trial.suggest_int("max_iter", 20, 500, log=True),
                "min_samples_leaf": trial.suggest_int("min_samples_leaf", 2, 100, log=True),
                "learning_rate": trial.suggest_float("learning_rate", 1e-3, 0.5, log=True)}
    if model.startswith("gp-"):
        return {"noise_level": trial.suggest_float("noise_level", 1e-3, 1.0, log=True)}
    if model == "ridge":
        return {"alphas": [trial.suggest_float("alpha", 1e-4, 1e4, log=True)]}
    if model == "lasso":
        return {"alphas": [trial.suggest_float("alpha", 1e-5, 1.0, log=True)]}
    if model == "elastic-net":
        return {"alphas": [trial.suggest_float("alpha", 1e-5, 1.0, log=True)],
                "l1_ratio": trial.suggest_float("l1_ratio", 0.05, 0.95)}
    return {}


class BaselineModel:
    """A fitted reducer + standardisation + regressor; :meth:`predict` takes a split's samples."""

    def __init__(self, config: BaselineConfig, channels: int):
        self.config, self.channels = config, channels
        self.reducer = make_reducer(config.reducer, channels, seed=config.seed)

    def features(self, data: SplitData, samples: np.ndarray) -> np.ndarray:
        """``(N, memory (D + 2))`` raw features of samples."""
        rows = data.windows[samples][:, -self.config.memory:]  # (N, M)
        scan = self.reducer.transform(data.scan[rows.reshape(-1)]).reshape(len(samples), rows.shape[1], -1)
        return np.concatenate([scan, data.driver[rows]], axis=2).reshape(len(samples), -1).astype(np.float64)

    def fit(self, data: SplitData, samples: np.ndarray, params: dict | None = None) -> BaselineModel:
        """Fit on ``samples`` of the training split (the reducer on those samples' frames only)."""
        self.reducer.fit(data.scan[np.unique(data.last[samples])])
        x = self.features(data, samples)
        self.mean, self.std = x.mean(axis=0), x.std(axis=0) + 1e-8
        y, w = data.target[data.last[samples]], data.weight[data.last[samples]]
        keep = _kernel_subset(self.config, w, len(samples))
        self.regressor = make_regressor(self.config.model, {**self.config.params, **(params or {})},
                                        n_features=x.shape[1], seed=self.config.seed)
        xs = (x - self.mean) / self.std
        if xs.shape[1] == 0:
            xs = np.zeros((len(xs), 1))
        with warnings.catch_warnings():
            # Bounds reached by a length scale, or a CV path that did not fully converge: expected on small data.
            from sklearn.exceptions import ConvergenceWarning

            warnings.simplefilter("ignore", ConvergenceWarning)
            if self.config.model.startswith("gp-"):
                self.regressor.fit(xs[keep], y[keep])  # the weights already shaped the subset
            else:
                self.regressor.fit(xs[keep], y[keep], sample_weight=w[keep])
        return self

    def predict(self, data: SplitData, samples: np.ndarray | None = None) -> np.ndarray:
        """The angular stick ``(N,)``."""
        samples = np.arange(len(data)) if samples is None else samples
        xs = (self.features(data, samples) - self.mean) / self.std
        if xs.shape[1] == 0:
            xs = np.zeros((len(xs), 1))
        return np.asarray(self.regressor.predict(xs), dtype=np.float32).reshape(-1)


def _kernel_subset(config: BaselineConfig, weight: np.ndarray, n: int) -> np.ndarray:
    if config.model not in KERNEL_MODELS or n <= config.max_kernel_points:
        return np.arange(n)
    rng = np.random.default_rng([config.seed, 11])
    p = weight / weight.sum() if weight.sum() > 0 else None
    return np.sort(rng.choice(n, config.max_kernel_points, replace=False, p=p))


def cross_validated_search(config: BaselineConfig, data: SplitData, samples: np.ndarray, channels: int,
                           progress: Callable[[str], None] | None = None) -> tuple[dict, float]:
    """Best hyperparameters by TPE over ``search_trials`` trials of grouped k-fold CV; returns (params, loss)."""
    import optuna
    from sklearn.model_selection import GroupKFold, KFold

    groups = data.episode[data.last[samples]]
    folds = min(config.folds, len(np.unique(groups)))
    splitter = GroupKFold(folds).split(samples, groups=groups) if folds >= 2 else KFold(
        min(config.folds, len(samples)), shuffle=True, random_state=config.seed).split(samples)
    splits = list(splitter)

    def objective(trial) -> float:
        params = search_space(config.model, trial)
        losses = []
        for fit_idx, score_idx in splits:
            model = BaselineModel(config, channels).fit(data, samples[fit_idx], params)
            last = data.last[samples[score_idx]]
            losses.append(weighted_mse(model.predict(data, samples[score_idx]), data.target[last], data.weight[last]))
        if progress is not None:
            progress(f"search: trial {trial.number + 1}/{config.search_trials}")
        return float(np.mean(losses))

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=config.seed))
    study.optimize(objective, n_trials=config.search_trials)
    best = optuna.trial.FixedTrial(study.best_params)
    return search_space(config.model, best), float(study.best_value)


@dataclass
class BaselineResult:
    """What :func:`train_baseline` returns."""

    model: BaselineModel
    summary: dict


def train_baseline(data: TrainingData, out: str | Path | None, config: BaselineConfig, *,
                   progress: Callable[[str], None] | None = None, extra_config: dict | None = None) -> BaselineResult:
    """Fit a baseline on the training split (searching hyperparameters if asked) and score every split."""
    from lad.learn.train import summarise

    started = time.perf_counter()
    train = data.split("train")
    samples = np.arange(len(train))
    if config.max_train_samples and len(samples) > config.max_train_samples:
        samples = np.unique(np.linspace(0, len(samples) - 1, config.max_train_samples).round().astype(np.int64))
    params, cv_loss = dict(config.params), None
    if config.search_trials:
        params, cv_loss = cross_validated_search(config, train, samples, data.channels, progress)
    if progress is not None:
        progress(f"fitting {config.model} on {config.reducer}")
    model = BaselineModel(config, data.channels).fit(train, samples, params)
    summary = summarise(model, data, None, predictor=lambda split: model.predict(split))
    summary.update(model=config.model, reducer=config.reducer, params=_plain(params), cv_loss=cv_loss,
                   seconds=round(time.perf_counter() - started, 2))
    if out is not None:
        out = Path(out)
        fitted = dataclasses.replace(config, params=_plain(params))  # retrains the same model without a search
        write_config(out, {"model": config.model, "baseline": fitted, **(extra_config or {})})
        with (out / PICKLE).open("wb") as handle:
            pickle.dump(model, handle)
        write_summary(out, summary)
    return BaselineResult(model, summary)


def _plain(params: dict) -> dict:
    return {k: (np.asarray(v).tolist() if isinstance(v, np.ndarray) else v) for k, v in params.items()}
