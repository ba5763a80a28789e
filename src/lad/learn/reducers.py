"""Scan reducers of chapter 4 (§4.2.2, table 4.2): fewer numbers per scan for the memoryless baselines.

Each reducer is fitted on the training split's scans only and maps ``(N, K)`` scans (the dataset's valid-
averaged, inverted scans in [0, 1]) to ``(N, D)``. Names:

=================== ===========================================================================
``full``            the K channels unchanged
``none``            no scan at all (D = 0: the driver's stick alone)
``subsample-N``     N channels at uniform angular spacing from straight ahead (N <= K)
``valid-average-N`` N groups of K/N neighbouring channels, each the mean of its readings that saw an
                    obstacle (non-zero), 0 when none did (the valid average, in the inverted domain)
``pca-P``           the principal components explaining P % of the training scans' variance
``autoencoder-N``   the N-unit code of a dense autoencoder with logistic sigmoid units, weight decay
                    and an L1 sparsity penalty on the code
=================== ===========================================================================

The thesis reduced 360 raw readings; a dataset built with ``--channels 720`` keeps every reading (an invalid or
out-of-range one reads 0), which makes ``subsample-256`` and friends meaningful. On a 72-channel dataset, a
reducer asking for more channels than K is an error that says so.
"""

from __future__ import annotations

import functools
import re

import numpy as np

from lad.core.errors import ConfigError

REDUCER_PATTERNS = ("full", "none", "subsample-N", "valid-average-N", "pca-P", "autoencoder-N")


class Identity:
    """``full``: the scan as it is."""

    def fit(self, scan: np.ndarray) -> Identity:
        return self

    def transform(self, scan: np.ndarray) -> np.ndarray:
        return scan


class NoScan:
    """``none``: no scan features."""

    def fit(self, scan: np.ndarray) -> NoScan:
        return self

    def transform(self, scan: np.ndarray) -> np.ndarray:
        return np.zeros((len(scan), 0), dtype=np.float32)


class Subsample:
    """``subsample-N``: channels ``round(i K / N)``, i = 0..N-1."""

    def __init__(self, n: int):
        self.n = n

    def fit(self, scan: np.ndarray) -> Subsample:
        self.index = np.round(np.arange(self.n) * scan.shape[1] / self.n).astype(np.int64) % scan.shape[1]
        return self

    def transform(self, scan: np.ndarray) -> np.ndarray:
        return scan[:, self.index]


class ValidAverage:
    """``valid-average-N``: groups of neighbouring channels centred on ``j 360° / N``; mean of non-zero values."""

    def __init__(self, n: int):
        self.n = n

    def fit(self, scan: np.ndarray) -> ValidAverage:
        return self

    def transform(self, scan: np.ndarray) -> np.ndarray:
        group = scan.shape[1] // self.n
        grouped = np.roll(scan, group // 2, axis=1).reshape(len(scan), self.n, group)
        valid = grouped > 0
        count = valid.sum(axis=2)
        return (np.where(valid, grouped, 0).sum(axis=2) / np.maximum(count, 1)).astype(np.float32)


class Pca:
    """``pca-P``: principal components explaining ``P`` % of the training variance."""

    def __init__(self, percent: float, seed: int):
        self.percent, self.seed = percent, seed

    def fit(self, scan: np.ndarray) -> Pca:
        from sklearn.decomposition import PCA

        self.pca = PCA(n_components=self.percent / 100.0, svd_solver="full", random_state=self.seed).fit(scan)
        return self

    def transform(self, scan: np.ndarray) -> np.ndarray:
        return self.pca.transform(scan).astype(np.float32)


class Autoencoder:
    """``autoencoder-N``: a dense sigmoid autoencoder K -> hidden -> N -> hidden -> K, trained to reconstruct the
    training scans (MSE + weight decay + L1 on the code); the encoder is the reducer. In JAX with optax.

    ``hidden = max(N, min(4 N, K))``. Weights start as torch initialises a dense layer (uniform in
    ``±1 / sqrt(in)``); Adam (learning rate 3e-3) with an L2 penalty added to the gradient (torch's ``Adam``
    ``weight_decay``), on shuffled batches of 256 scans.

    Args:
        n: code size.
        seed: initial weights and sample order.
        epochs: passes over the training scans.
        sparsity: weight of the L1 penalty on the code.
        weight_decay: Adam's L2 penalty.

    Attributes (after :meth:`fit`):
        losses: the mean training loss of each epoch.
    """

    batch_size = 256
    learning_rate = 3e-3

    def __init__(self, n: int, seed: int, *, epochs: int = 30, sparsity: float = 1e-4, weight_decay: float = 1e-5):
        self.n, self.seed, self.epochs, self.sparsity, self.weight_decay = n, seed, epochs, sparsity, weight_decay

    def fit(self, scan: np.ndarray) -> Autoencoder:
        import jax.numpy as jnp

        K = scan.shape[1]
        hidden = max(self.n, min(4 * self.n, K))
        rng = np.random.default_rng(self.seed)
        sizes = [K, hidden, self.n, hidden, K]  # encoder: layers 0, 1; decoder: layers 2, 3
        params = []
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
            bound = 1.0 / np.sqrt(fan_in)
            params.append((jnp.asarray(rng.uniform(-bound, bound, (fan_in, fan_out)), jnp.float32),
                           jnp.asarray(rng.uniform(-bound, bound, fan_out), jnp.float32)))
        init, step = _autoencoder_step()
        state = init(params)
        hyper = (jnp.float32(self.learning_rate), jnp.float32(self.weight_decay), jnp.float32(self.sparsity))
        x = np.ascontiguousarray(scan, dtype=np.float32)
        self.losses = []
        size = min(self.batch_size, len(x))
        for _ in range(self.epochs):
            order = rng.permutation(len(x))
            total = 0.0
            for start in range(0, len(order), size):
                rows = order[start:start + size]
                # the last, shorter batch padded to the batch's shape (one compiled step), the padding masked out
                batch, mask = np.zeros((size, K), np.float32), np.arange(size) < len(rows)
                batch[:len(rows)] = x[rows]
                params, state, loss = step(params, state, batch, mask, *hyper)
                total += float(loss) * len(rows)
            self.losses.append(total / max(len(x), 1))
        self.encoder, self.decoder = params[:2], params[2:]
        return self

    def transform(self, scan: np.ndarray) -> np.ndarray:
        """The code ``(N, n)`` float32 of scans ``(N, K)``."""
        return np.asarray(_dense_sigmoid(self.encoder, np.ascontiguousarray(scan, dtype=np.float32)))

    def reconstruct(self, scan: np.ndarray) -> np.ndarray:
        """Scans ``(N, K)`` through the code and back: what the code keeps of them, float32."""
        return np.asarray(_dense_sigmoid(self.decoder, self.transform(scan)))


@functools.cache
def _autoencoder_step():
    """``(init, step)``: the optimiser state of parameters, ``init(params) -> state``, and one Adam step of the
    autoencoder, ``step(params, state, batch (n, K), mask (n,), learning_rate, weight_decay, sparsity) ->
    (params, state, loss)`` on the batch's rows where ``mask`` is true, compiled once per process and shape.
    The L2 penalty is added to the gradient before Adam, as torch's ``Adam(weight_decay=...)`` does."""
    import jax
    import jax.numpy as jnp
    import optax

    def optimiser(learning_rate, weight_decay):
        return optax.chain(optax.add_decayed_weights(weight_decay), optax.adam(learning_rate))

    def loss_of(params, batch, mask, sparsity):  # the mean squared error and mean |code| over the masked rows
        code = _dense_sigmoid(params[:2], batch)
        error = jnp.mean((_dense_sigmoid(params[2:], code) - batch) ** 2, axis=1)
        rows = jnp.sum(mask)
        return jnp.sum(mask * error) / rows + sparsity * jnp.sum(mask * jnp.mean(jnp.abs(code), axis=1)) / rows

    @jax.jit
    def step(params, state, batch, mask, learning_rate, weight_decay, sparsity):
        loss, grads = jax.value_and_grad(loss_of)(params, batch, mask, sparsity)
        updates, state = optimiser(learning_rate, weight_decay).update(grads, state, params)
        return optax.apply_updates(params, updates), state, loss

    return optimiser(0.0, 0.0).init, step  # Adam's state does not depend on its hyperparameters


def _dense_sigmoid(layers, x):
    """Dense layers ``[(weight (in, out), bias (out,)), ...]``, each followed by the logistic sigmoid."""
    import jax

    for weight, bias in layers:
        x = jax.nn.sigmoid(x @ weight + bias)
    return x


def make_reducer(name: str, channels: int, *, seed: int = 0):
    """The reducer called ``name`` for scans of ``channels`` (K) channels.

    Raises:
        ConfigError: an unknown name, or a size the dataset cannot give.
    """
    if name == "full":
        return Identity()
    if name == "none":
        return NoScan()
    match = re.fullmatch(r"(subsample|valid-average|pca|autoencoder)-(\d+)", name)
    if not match:
        raise ConfigError("reducer", "name", name, "one of " + ", ".join(REDUCER_PATTERNS) + " (e.g. pca-90)")
    kind, n = match.group(1), int(match.group(2))
    if kind == "pca":
        if not 0 < n <= 100:
            raise ConfigError("reducer", "pca-P", name, "P a percentage of variance in 1..100")
        return Pca(min(n, 99.999), seed)
    if not 1 <= n <= channels:
        raise ConfigError("reducer", kind, name, f"1..{channels} channels (the dataset's K); build the dataset with "
                          "--channels 720 to keep every reading")
    if kind == "subsample":
        return Subsample(n)
    if kind == "valid-average":
        if channels % n:
            raise ConfigError("reducer", kind, name, f"a divisor of the dataset's {channels} channels")
        return ValidAverage(n)
    return Autoencoder(n, seed)
