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
    training scans (MSE + weight decay + L1 on the code); the encoder is the reducer.

    Args:
        n: code size.
        seed: initial weights and sample order.
        epochs: passes over the training scans.
        sparsity: weight of the L1 penalty on the code.
        weight_decay: Adam's L2 penalty.
    """

    def __init__(self, n: int, seed: int, *, epochs: int = 30, sparsity: float = 1e-4, weight_decay: float = 1e-5):
        self.n, self.seed, self.epochs, self.sparsity, self.weight_decay = n, seed, epochs, sparsity, weight_decay

    def fit(self, scan: np.ndarray) -> Autoencoder:
        import torch
        from torch import nn

        torch.manual_seed(self.seed)
        K = scan.shape[1]
        hidden = max(self.n, min(4 * self.n, K))
        self.encoder = nn.Sequential(nn.Linear(K, hidden), nn.Sigmoid(), nn.Linear(hidden, self.n), nn.Sigmoid())
        decoder = nn.Sequential(nn.Linear(self.n, hidden), nn.Sigmoid(), nn.Linear(hidden, K), nn.Sigmoid())
        params = [*self.encoder.parameters(), *decoder.parameters()]
        optimiser = torch.optim.Adam(params, lr=3e-3, weight_decay=self.weight_decay)
        x = torch.from_numpy(np.ascontiguousarray(scan, dtype=np.float32))
        rng = np.random.default_rng(self.seed)
        self.losses = []
        for _ in range(self.epochs):
            order = rng.permutation(len(x))
            total = 0.0
            for start in range(0, len(order), 256):
                batch = x[order[start:start + 256]]
                code = self.encoder(batch)
                loss = torch.mean((decoder(code) - batch) ** 2) + self.sparsity * code.abs().mean()
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
                total += loss.item() * len(batch)
            self.losses.append(total / max(len(x), 1))
        self.encoder.eval()
        return self

    def transform(self, scan: np.ndarray) -> np.ndarray:
        import torch

        with torch.no_grad():
            return self.encoder(torch.from_numpy(np.ascontiguousarray(scan, dtype=np.float32))).numpy()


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
