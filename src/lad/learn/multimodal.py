"""Multimodal-autoencoder pre-training of GLAD's input paths (thesis §5.3.1, after Ngiam et al. 2011; a
negative result there, re-examinable here with ``lad train --pretrain-epochs N``).

The training samples are tripled — as they are, with the driver's commands zeroed, and with the scan zeroed —
and GLAD's two input paths (scan convolutions + scan GRU, driver GRU) are trained as the encoder of an
autoencoder whose linear decoder reconstructs the *full* input from the merged state: the last frame's scan
``(K,)`` and the driver's window ``(T, 2)``. Reconstructing a missing modality from the other forces the
encoder to learn how they correlate. The decoder is then dropped; the pre-trained paths start the supervised
training (they keep training with it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from lad.learn.glad_config import GladConfig
from lad.learn.inputs import SplitData

if TYPE_CHECKING:
    import torch

    from lad.learn.glad import GladNet

ENCODER = ("scan_conv.", "scan_gru.", "driver_gru.")  # the parameters pre-training trains (and the decoder's)


def pretraining_items(samples: np.ndarray) -> np.ndarray:
    """``(3 N, 2)`` each sample three times with its mode: 0 as it is, 1 without the driver, 2 without the scan."""
    return np.stack(np.meshgrid(samples, np.arange(3), indexing="ij"), axis=-1).reshape(-1, 2)


def _encode(model: GladNet, scan: torch.Tensor, driver: torch.Tensor) -> torch.Tensor:
    import torch

    B, T, K = scan.shape
    features = model.scan_features(scan.reshape(B * T, K)).reshape(B, T, -1)
    _, scan_state = model.scan_gru(features)
    _, driver_state = model.driver_gru(driver)
    return torch.cat([scan_state[0], driver_state[0]], dim=-1)  # (B, H_s + H_d)


def pretrain_multimodal(model: GladNet, train: SplitData, *, epochs: int, seed: int, batch_size: int = 32,
                        learning_rate: float = 1e-3, samples: np.ndarray | None = None) -> list[float]:
    """Pre-train ``model``'s input paths in place on ``samples`` of the training split (all when None); returns
    the reconstruction loss of each epoch."""
    import torch
    from torch import nn

    samples = np.arange(len(train)) if samples is None else np.asarray(samples)
    torch.manual_seed(seed)
    T, K = train.windows.shape[1], model.channels
    hidden = model.config.scan_hidden + model.config.driver_hidden
    decoder = nn.Linear(hidden, K + 2 * T)
    params = [*model.scan_conv.parameters(), *model.scan_gru.parameters(), *model.driver_gru.parameters(),
              *decoder.parameters()]
    optimiser = torch.optim.Adam(params, lr=learning_rate)
    rng = np.random.default_rng([seed, 17])
    items = pretraining_items(samples)
    losses = []
    model.train()
    for _ in range(epochs):
        order = items[rng.permutation(len(items))]
        total = 0.0
        for start in range(0, len(order), batch_size):
            chunk = order[start:start + batch_size]
            b = train.batch(chunk[:, 0])
            scan, driver = torch.from_numpy(b["scan"]), torch.from_numpy(b["driver"])
            full = torch.cat([scan[:, -1], driver.reshape(len(chunk), -1)], dim=1)  # (B, K + 2T)
            mode = torch.from_numpy(chunk[:, 1])
            scan_in = scan * (mode != 2).float()[:, None, None]
            driver_in = driver * (mode != 1).float()[:, None, None]
            loss = torch.mean((decoder(_encode(model, scan_in, driver_in)) - full) ** 2)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            total += loss.item() * len(chunk)
        losses.append(total / len(order))
    return losses


def pretrain_multimodal_jax(params: dict, config: GladConfig, train: SplitData, *, epochs: int, seed: int,
                            batch_size: int = 32, learning_rate: float = 1e-3, samples: np.ndarray | None = None
                            ) -> tuple[dict, list[float]]:
    """:func:`pretrain_multimodal` for the JAX network: the same items, order (numpy stream ``[seed, 17]``),
    decoder (torch's default initialisation, numpy stream ``[seed, 18]``) and Adam; the last batch of an epoch
    padded with rows that count nothing (one compiled step). Returns the parameters (the input paths trained,
    the head as it was) and the reconstruction loss of each epoch."""
    import jax
    import jax.numpy as jnp

    from lad.learn.glad_jax import adam_init, adam_update, gru_last_state, scan_features

    samples = np.arange(len(train)) if samples is None else np.asarray(samples)
    T, K = train.windows.shape[1], train.scan.shape[1]
    hidden = config.scan_hidden + config.driver_hidden
    init = np.random.default_rng([seed, 18])
    bound = 1.0 / np.sqrt(hidden)
    decoder = {"weight": init.uniform(-bound, bound, (K + 2 * T, hidden)).astype(np.float32),
               "bias": init.uniform(-bound, bound, (K + 2 * T,)).astype(np.float32)}
    trained = {**{k: v for k, v in params.items() if k.startswith(ENCODER)},
               **{f"decoder.{k}": jnp.asarray(v) for k, v in decoder.items()}}

    def loss_of(trained, scan, driver, mode, valid):
        b = scan.shape[0]
        full = jnp.concatenate([scan[:, -1], driver.reshape(b, -1)], axis=1)  # (B, K + 2T)
        scan_in = scan * (mode != 2)[:, None, None]
        driver_in = driver * (mode != 1)[:, None, None]
        features = scan_features(trained, config, scan_in.reshape(b * T, K)).reshape(b, T, -1)
        merged = jnp.concatenate([gru_last_state(trained, "scan_gru", features),
                                  gru_last_state(trained, "driver_gru", driver_in)], axis=-1)
        decoded = merged @ trained["decoder.weight"].T + trained["decoder.bias"]
        per_row = jnp.mean((decoded - full) ** 2, axis=1)
        return jnp.sum(valid * per_row) / jnp.sum(valid)

    @jax.jit
    def step(trained, adam, scan, driver, mode, valid):
        loss, grads = jax.value_and_grad(loss_of)(trained, scan, driver, mode, valid)
        trained, adam = adam_update(trained, grads, adam, learning_rate=learning_rate)
        return trained, adam, loss

    adam = adam_init(trained)
    rng = np.random.default_rng([seed, 17])
    items = pretraining_items(samples)
    losses = []
    for _ in range(epochs):
        order = items[rng.permutation(len(items))]
        total = []
        for start in range(0, len(order), batch_size):
            chunk = order[start:start + batch_size]
            n, pad = len(chunk), batch_size - len(chunk)
            b = train.batch(np.pad(chunk[:, 0], (0, pad)))
            trained, adam, loss = step(trained, adam, b["scan"], b["driver"], np.pad(chunk[:, 1], (0, pad)),
                                       np.r_[np.ones(n, np.float32), np.zeros(pad, np.float32)])
            total.append(loss * n)
        losses.append(float(jnp.sum(jnp.stack(total))) / len(order))
    return {**params, **{k: v for k, v in trained.items() if not k.startswith("decoder.")}}, losses
