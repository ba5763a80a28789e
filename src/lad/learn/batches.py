"""Batches of overlapping windows, the way GLAD trains and predicts on them.

A sample is the window of the ``T`` frames up to one frame, so consecutive samples of an episode share
``T - 1`` frames. Convolving each window's frames separately would convolve every frame ``T`` times an epoch;
a :class:`FrameBatch` instead holds the batch's *distinct* frames once, with each window as rows into them, and
``forward_frames`` (:mod:`lad.learn.glad`, :mod:`lad.learn.glad_jax`) convolves each frame once and lets autograd
sum its gradient over every window that holds it — the same loss and gradients as convolving each window,
only not recomputed.

That only pays when a batch's windows overlap, so :func:`epoch_batches` makes each batch of *runs*:
``run_length`` consecutive samples of the split (a run starts at an offset drawn per epoch, so its boundaries
move from epoch to epoch), ``batch_size // run_length`` runs per batch, drawn in a random order. A run of 32
windows holds 32 + T - 1 = 51 frames instead of 640.

Example:
    >>> import numpy as np
    >>> batches = epoch_batches(np.arange(100), np.random.default_rng(0), batch_size=64, run_length=16)
    >>> sorted(np.concatenate(batches).tolist()) == list(range(100))
    True
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from lad.learn.inputs import SplitData


class FrameBatch(NamedTuple):
    """Samples as distinct frames and rows into them (what :meth:`GladNet.forward_frames` and
    :func:`lad.learn.glad_jax.forward_frames` read), as numpy arrays (``torch.from_numpy`` shares them).

    Attributes:
        frames: ``(U, K)`` float32 the distinct frames' scans.
        windows: ``(B, T)`` int64 rows of ``frames`` of each sample's window.
        driver: ``(B, T, 2)`` float32 the driver's stick over each window.
        target: ``(B,)`` float32 the assistant's angular stick at each sample's frame.
        weight: ``(B,)`` float32 each sample's weight.
    """

    frames: np.ndarray
    windows: np.ndarray
    driver: np.ndarray
    target: np.ndarray
    weight: np.ndarray


def gather(split: SplitData, samples: np.ndarray, weight: np.ndarray | None = None) -> FrameBatch:
    """The samples ``samples (B,)`` of ``split`` as a :class:`FrameBatch`.

    Args:
        split: the split the samples index.
        samples: ``(B,)`` sample indices (rows of ``split.windows``).
        weight: ``(F,)`` per-frame weights replacing the split's (e.g. LUPI's); None: the split's.
    """
    rows = split.windows[samples]  # (B, T)
    unique, inverse = np.unique(rows, return_inverse=True)
    last = rows[:, -1]
    frame_weight = split.weight if weight is None else weight
    return FrameBatch(frames=split.scan[unique], windows=inverse.reshape(rows.shape).astype(np.int64),
                      driver=split.driver[rows], target=split.target[last],
                      weight=np.ascontiguousarray(frame_weight[last], dtype=np.float32))


def frame_capacity(batch_size: int, run_length: int, window: int) -> int:
    """The most distinct frames a batch of :func:`epoch_batches` holds when its samples are consecutive:
    ``batch_size // run_length`` runs of at most ``run_length + window - 1`` frames (at most ``batch_size x
    window``). A padded batch of this many frames has one shape for the whole training."""
    runs = max(1, batch_size // run_length)
    return min(max(batch_size, run_length) * window, runs * (run_length + window - 1))


def pad_batch(batch: FrameBatch, samples: int, frames: int) -> FrameBatch:
    """``batch`` padded to ``samples`` windows and ``frames`` frames: zero frames, windows of frame 0, zero
    driver and target, and weight 0, so the loss and its gradients are those of ``batch`` (a compiled step then
    sees one shape). ``frames`` must be at least ``len(batch.frames)`` and ``samples`` at least its windows."""
    extra_samples, extra_frames = samples - len(batch.target), frames - len(batch.frames)
    if extra_samples < 0 or extra_frames < 0:
        raise ValueError(f"cannot pad a batch of {len(batch.target)} windows and {len(batch.frames)} frames to "
                         f"{samples} and {frames}")
    if not (extra_samples or extra_frames):
        return batch
    return FrameBatch(frames=np.pad(batch.frames, ((0, extra_frames), (0, 0))),
                      windows=np.pad(batch.windows, ((0, extra_samples), (0, 0))),
                      driver=np.pad(batch.driver, ((0, extra_samples), (0, 0), (0, 0))),
                      target=np.pad(batch.target, (0, extra_samples)),
                      weight=np.pad(batch.weight, (0, extra_samples)))


def epoch_batches(samples: np.ndarray, rng: np.random.Generator, *, batch_size: int, run_length: int
                  ) -> list[np.ndarray]:
    """One epoch's batches: ``samples (N,)`` cut into runs of ``run_length`` consecutive entries at an offset
    drawn from ``rng``, the runs shuffled, ``batch_size // run_length`` runs per batch (at least one).

    Every sample is in exactly one batch. Runs are consecutive entries of ``samples``; for the windows of a
    run to overlap, ``samples`` should be in the split's order (as :func:`lad.learn.inputs.load_training_data`
    gives them: episode by episode, frame by frame).
    """
    samples = np.asarray(samples)
    # Runs of one sample need no offset: the epoch is then rng.permutation(samples), as the thesis drew it.
    offset = int(rng.integers(run_length)) if 1 < run_length < len(samples) else 0
    cuts = np.arange(offset or run_length, len(samples), run_length)
    runs = [run for run in np.split(samples, cuts) if len(run)]
    order = rng.permutation(len(runs))
    per_batch = max(1, batch_size // run_length)
    return [np.concatenate([runs[i] for i in order[start:start + per_batch]])
            for start in range(0, len(order), per_batch)]
