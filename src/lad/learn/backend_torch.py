"""Training GLAD with PyTorch: the learner :func:`lad.learn.train.train_glad` drives when ``backend="torch"``.

The network is :class:`lad.learn.glad.GladNet`, the optimiser ``torch.optim.Adam``; torch's global seed is set
from the run's seed before the weights are drawn (so weights, dropout and the pre-training's decoder follow it),
and ``torch.set_num_threads(threads)`` holds while the learner exists (:meth:`TorchLearner.close` restores it).
"""

from __future__ import annotations

import numpy as np
import torch

from lad.learn.batches import FrameBatch, gather
from lad.learn.glad import GladNet
from lad.learn.glad_config import GladConfig
from lad.learn.inputs import SplitData


def torch_batch(batch: FrameBatch) -> FrameBatch:
    """A numpy :class:`FrameBatch` as torch tensors (sharing the memory)."""
    return FrameBatch(*(torch.from_numpy(np.ascontiguousarray(v)) for v in batch))


def batch_loss(model: GladNet, batch: FrameBatch) -> torch.Tensor:
    """The training objective on a :class:`lad.learn.batches.FrameBatch`: ``sum(w (p - y)^2) / sum(w)``."""
    b = torch_batch(batch)
    prediction = model.forward_frames(b.frames, b.windows, b.driver)  # (B,)
    return torch.sum(b.weight * (prediction - b.target) ** 2) / torch.sum(b.weight)


def predict(model: GladNet, data: SplitData, samples: np.ndarray | None = None, batch: int = 1024) -> np.ndarray:
    """The model's angular stick ``(N,)`` for samples of a split (all when ``samples`` is None), ``batch``
    consecutive samples at a time (each distinct frame of them convolved once)."""
    samples = np.arange(len(data)) if samples is None else samples
    model.eval()
    out = np.empty(len(samples), dtype=np.float32)
    with torch.no_grad():
        for start in range(0, len(samples), batch):
            b = torch_batch(gather(data, samples[start:start + batch]))
            out[start:start + batch] = model.forward_frames(b.frames, b.windows, b.driver).numpy()
    return out


class TorchLearner:
    """:class:`GladNet` and its Adam, stepped on frame batches (the arguments as :class:`JaxLearner`'s)."""

    backend = "torch"

    def __init__(self, config: GladConfig, *, channels: int, window: int, seed: int, threads: int,
                 batch_size: int, run_length: int, learning_rate: float, weight_decay: float):
        self._threads = torch.get_num_threads()
        torch.set_num_threads(threads)
        torch.manual_seed(seed)
        self.seed, self.threads = seed, threads
        self.model = GladNet(config, channels=channels)
        self.optimiser = torch.optim.Adam(self.model.parameters(), lr=learning_rate, weight_decay=weight_decay)

    def step(self, batch: FrameBatch) -> torch.Tensor:
        """One Adam step on ``batch``; returns the loss."""
        self.model.train()
        loss = batch_loss(self.model, batch)
        self.optimiser.zero_grad()
        loss.backward()
        self.optimiser.step()
        return loss.detach()

    def predict(self, data: SplitData, samples: np.ndarray | None = None) -> np.ndarray:
        """The angular stick ``(N,)`` for samples of a split (eval mode)."""
        return predict(self.model, data, samples)

    def arrays(self) -> dict[str, np.ndarray]:
        """The parameters as numpy arrays (the state_dict's names; a copy)."""
        return {k: v.detach().numpy().copy() for k, v in self.model.state_dict().items()}

    def load(self, arrays) -> None:
        """Take the parameters ``arrays`` (the state_dict's names and shapes)."""
        self.model.load_state_dict({k: torch.from_numpy(np.asarray(v)) for k, v in arrays.items()})
        self.model.eval()

    def pretrain(self, train: SplitData, *, epochs: int, batch_size: int, learning_rate: float,
                 samples: np.ndarray) -> list[float]:
        """Multimodal pre-training of the input paths (:func:`lad.learn.multimodal.pretrain_multimodal`)."""
        from lad.learn.multimodal import pretrain_multimodal

        return pretrain_multimodal(self.model, train, epochs=epochs, seed=self.seed, batch_size=batch_size,
                                   learning_rate=learning_rate, samples=samples)

    def state(self) -> dict:
        """What a run records of the learner beyond the weights (``checkpoint.pt`` takes the optimiser's)."""
        return {"backend": "torch", "torch_threads": self.threads}

    def close(self) -> None:
        """Give back torch's thread count of before."""
        torch.set_num_threads(self._threads)
