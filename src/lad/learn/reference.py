"""The reference training loop: batches of independent windows, each window's frames convolved on their own.

This is how GLAD was trained before :mod:`lad.learn.batches` (and how the thesis describes it: Adam, batches of
32 windows drawn at random): every sample gathers its ``(T, K)`` window and the network convolves all ``T``
frames of it, so a frame is convolved ``T`` times an epoch. It is kept only as the yardstick that
``lad bench train`` times against and that the equivalence test compares :func:`lad.learn.train.batch_loss`
with; :func:`lad.learn.train.train_glad` is the one path users train with.

Example:
    >>> from lad.learn.inputs import load_training_data  # doctest: +SKIP
    >>> model, validation = train_reference(load_training_data("out/dataset"), epochs=3)  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from lad.learn.glad import GladNet
from lad.learn.glad_config import GladConfig
from lad.learn.inputs import SplitData, TrainingData, weighted_mse

BATCH_SIZE = 32  # the thesis' batch
LEARNING_RATE = 1e-3


def reference_loss(model: GladNet, split: SplitData, samples: np.ndarray, weight: np.ndarray | None = None
                   ) -> torch.Tensor:
    """``sum(w (p - y)^2) / sum(w)`` over ``samples (B,)`` of ``split``, each window convolved on its own.

    Args:
        model: the network.
        split: the split the samples index.
        samples: ``(B,)`` sample indices.
        weight: ``(F,)`` per-frame weights replacing the split's; None: the split's.
    """
    b = split.batch(samples)
    w = torch.from_numpy((split.weight if weight is None else weight)[split.windows[samples, -1]])
    prediction = model(torch.from_numpy(b["scan"]), torch.from_numpy(b["driver"]))
    return torch.sum(w * (prediction - torch.from_numpy(b["target"])) ** 2) / torch.sum(w)


def reference_predict(model: GladNet, split: SplitData, batch: int = 1024) -> np.ndarray:
    """The model's angular stick ``(N,)`` for every sample of ``split``, each window convolved on its own."""
    model.eval()
    out = np.empty(len(split), dtype=np.float32)
    with torch.no_grad():
        for start in range(0, len(split), batch):
            b = split.batch(np.arange(start, min(start + batch, len(split))))
            out[start:start + batch] = model(torch.from_numpy(b["scan"]), torch.from_numpy(b["driver"])).numpy()
    return out


def train_reference(data: TrainingData, *, model_config: GladConfig | None = None, epochs: int, seed: int = 0,
                    threads: int = 1, batch_size: int = BATCH_SIZE, learning_rate: float = LEARNING_RATE,
                    samples: np.ndarray | None = None, progress: Callable[[int, int], None] | None = None
                    ) -> tuple[GladNet, list[float]]:
    """Train for exactly ``epochs`` epochs (no early stopping) on the training split.

    Args:
        data: the dataset.
        model_config: the architecture (default: :class:`GladConfig`'s).
        epochs: passes over the training samples.
        seed: initial weights, dropout and the order of samples.
        threads: torch CPU threads.
        batch_size: samples per step.
        learning_rate: Adam's step size.
        samples: training sample indices (None: all).
        progress: called after each epoch as ``progress(epoch, epochs)``.

    Returns:
        The model after the last epoch and the validation split's weighted MSE after each epoch.
    """
    train, val = data.split("train"), data.split("validation")
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        torch.manual_seed(seed)
        rng = np.random.default_rng(seed)
        model = GladNet(model_config or GladConfig(), channels=data.channels)
        optimiser = torch.optim.Adam(model.parameters(), lr=learning_rate)
        samples = np.arange(len(train)) if samples is None else np.asarray(samples)
        validation = []
        for epoch in range(1, epochs + 1):
            model.train()
            order = rng.permutation(samples)
            for start in range(0, len(order), batch_size):
                chunk = order[start:start + batch_size]
                if float(train.weight[train.windows[chunk, -1]].sum()) <= 0:
                    continue
                loss = reference_loss(model, train, chunk)
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
            prediction = reference_predict(model, val)
            validation.append(weighted_mse(prediction, val.target[val.last], val.weight[val.last]))
            if progress is not None:
                progress(epoch, epochs)
        model.eval()
        return model, validation
    finally:
        torch.set_num_threads(previous)
