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

import numpy as np
import torch
from torch import nn

from lad.learn.glad import GladNet
from lad.learn.inputs import SplitData


def _encode(model: GladNet, scan: torch.Tensor, driver: torch.Tensor) -> torch.Tensor:
    B, T, K = scan.shape
    features = model.scan_features(scan.reshape(B * T, K)).reshape(B, T, -1)
    _, scan_state = model.scan_gru(features)
    _, driver_state = model.driver_gru(driver)
    return torch.cat([scan_state[0], driver_state[0]], dim=-1)  # (B, H_s + H_d)


def pretrain_multimodal(model: GladNet, train: SplitData, *, epochs: int, seed: int, batch_size: int = 32,
                        learning_rate: float = 1e-3, samples: np.ndarray | None = None) -> list[float]:
    """Pre-train ``model``'s input paths in place on ``samples`` of the training split (all when None); returns
    the reconstruction loss of each epoch."""
    samples = np.arange(len(train)) if samples is None else np.asarray(samples)
    torch.manual_seed(seed)
    T, K = train.windows.shape[1], model.channels
    hidden = model.config.scan_hidden + model.config.driver_hidden
    decoder = nn.Linear(hidden, K + 2 * T)
    params = [*model.scan_conv.parameters(), *model.scan_gru.parameters(), *model.driver_gru.parameters(),
              *decoder.parameters()]
    optimiser = torch.optim.Adam(params, lr=learning_rate)
    rng = np.random.default_rng([seed, 17])
    # Each sample three times: 0 as it is, 1 without the driver, 2 without the scan.
    items = np.stack(np.meshgrid(samples, np.arange(3), indexing="ij"), axis=-1).reshape(-1, 2)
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
