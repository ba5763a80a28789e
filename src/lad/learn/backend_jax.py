"""Training GLAD with JAX: the learner :func:`lad.learn.train.train_glad` drives when ``backend="jax"``.

One training step (forward over a frame batch, gradients, torch's Adam) is one XLA program, compiled once per
process for each architecture and batch shape: every batch is padded to ``max(batch_size, run_length)``
windows and :func:`lad.learn.batches.frame_capacity` frames with weight-0 rows, so an epoch's last, shorter
batch needs no second compilation. The dropout masks of step ``t`` come from ``fold_in(key(seed), t)``.

**Threads.** XLA fixes its CPU threading when jax is first imported in a process, from ``XLA_FLAGS``.
:func:`configure_threads` sets it before that import: ``threads=1`` turns XLA's multi-threaded Eigen off (one
core, what a campaign worker uses: one worker process per core); ``threads>1`` leaves XLA's default, its pool
over every core of the machine (XLA takes no thread count). A process that imported jax already keeps its
threading; :func:`jax_threads` says which one it has (recorded in the run's summary). For bit-for-bit repeatable
runs, use the same ``threads`` (and machine).

**Compilation cache.** Compiling a training step takes seconds (about 6 s for GLAD on one core of this
machine). A process keeps its compiled steps, and jax's persistent compilation cache keeps them on disk across
processes (campaign workers, tuner trials, ``lad train`` runs): in ``$LAD_JAX_CACHE``, by default
``$XDG_CACHE_HOME/lad/jax`` (``~/.cache/lad/jax``); ``LAD_JAX_CACHE=`` (empty) turns it off.
"""

from __future__ import annotations

import functools
import os
import sys
import warnings
from pathlib import Path

import numpy as np

from lad.learn.batches import FrameBatch, frame_capacity, gather, pad_batch
from lad.learn.glad_config import GladConfig
from lad.learn.inputs import SplitData

ONE_THREAD_FLAGS = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
CACHE_ENV = "LAD_JAX_CACHE"
PREDICT_BATCH = 1024  # windows per compiled prediction (shorter splits and last batches are padded to it)


def configure_threads(threads: int) -> str:
    """Set ``XLA_FLAGS`` for ``threads`` if jax is not imported yet in this process; return the threading the
    process has (:func:`jax_threads`)."""
    if "jax" not in sys.modules:
        flags = os.environ.get("XLA_FLAGS", "")
        if threads == 1 and "xla_cpu_multi_thread_eigen" not in flags:
            os.environ["XLA_FLAGS"] = f"{flags} {ONE_THREAD_FLAGS}".strip()
        cache = os.environ.get(CACHE_ENV, str(Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
                                              / "lad" / "jax"))
        import jax

        if cache:
            jax.config.update("jax_compilation_cache_dir", cache)
            jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)
    got = jax_threads()
    if got != ("1" if threads == 1 else "all"):
        warnings.warn(f"jax was imported before training with threads={threads}: it keeps XLA's threading of "
                      f"that import ({got}); start a new process to change it", stacklevel=3)
    return got


def jax_threads() -> str:
    """``"1"`` if this process' XLA runs on one thread, ``"all"`` if on its pool over every core."""
    return "1" if "xla_cpu_multi_thread_eigen=false" in os.environ.get("XLA_FLAGS", "") else "all"


@functools.lru_cache(maxsize=16)
def _train_step(config: GladConfig):
    """The jitted step ``(params, adam, batch arrays, key, lr, wd) -> (params, adam, loss)`` of ``config``."""
    import jax

    from lad.learn.glad_jax import adam_update, batch_loss

    def step(params, adam, frames, windows, driver, target, weight, key, learning_rate, weight_decay):
        dropout_key = jax.random.fold_in(key, adam.step)
        loss, grads = jax.value_and_grad(batch_loss)(params, config, frames, windows, driver, target, weight,
                                                     dropout_key)
        params, adam = adam_update(params, grads, adam, learning_rate=learning_rate, weight_decay=weight_decay)
        return params, adam, loss

    return jax.jit(step)


@functools.lru_cache(maxsize=16)
def _predict(config: GladConfig):
    import jax

    from lad.learn.glad_jax import forward_frames

    return jax.jit(lambda params, frames, windows, driver: forward_frames(params, config, frames, windows, driver))


def predict(params, config: GladConfig, data: SplitData, samples: np.ndarray | None = None) -> np.ndarray:
    """The angular stick ``(N,)`` of the JAX network ``params`` for samples of a split (all when None),
    :data:`PREDICT_BATCH` consecutive samples at a time. Each batch is padded to ``PREDICT_BATCH`` windows and
    ``PREDICT_BATCH + T - 1`` frames (all that consecutive samples hold), so one compiled program predicts
    every split; scattered samples take the next multiple of that."""
    samples = np.arange(len(data)) if samples is None else np.asarray(samples)
    out = np.empty(len(samples), dtype=np.float32)
    run = _predict(config)
    for start in range(0, len(samples), PREDICT_BATCH):
        chunk = samples[start:start + PREDICT_BATCH]
        b = gather(data, chunk)
        capacity = PREDICT_BATCH + data.windows.shape[1] - 1
        b = pad_batch(b, PREDICT_BATCH, -(-len(b.frames) // capacity) * capacity)
        out[start:start + len(chunk)] = np.asarray(run(params, b.frames, b.windows.astype(np.int32), b.driver)
                                                   )[:len(chunk)]
    return out


class JaxLearner:
    """GLAD's parameters and Adam's state in JAX, stepped on frame batches.

    Args:
        config: the architecture.
        channels: K, the scan channels.
        window: T, frames per window.
        seed: initial weights (numpy stream ``[seed, 1]``) and dropout (``jax.random.key(seed)``).
        threads: see the module's docstring.
        batch_size, run_length: the batches' shape (:func:`lad.learn.batches.epoch_batches`).
        learning_rate: Adam's step size.
        weight_decay: Adam's L2 term.
    """

    backend = "jax"

    def __init__(self, config: GladConfig, *, channels: int, window: int, seed: int, threads: int,
                 batch_size: int, run_length: int, learning_rate: float, weight_decay: float):
        self.threads = configure_threads(threads)
        import jax
        import jax.numpy as jnp

        from lad.learn.glad_jax import adam_init, init_params

        self.config, self.channels, self.window, self.seed = config, channels, window, seed
        self.params = {k: jnp.asarray(v) for k, v in init_params(config, channels,
                                                                  np.random.default_rng([seed, 1])).items()}
        self.adam = adam_init(self.params)
        self.key = jax.random.key(seed)
        self.samples = max(batch_size, run_length)
        self.frames = frame_capacity(batch_size, run_length, window)
        self.learning_rate = np.float32(learning_rate)
        self.weight_decay = np.float32(weight_decay)
        self.model = self  # what TrainResult.model holds for this backend

    def step(self, batch: FrameBatch):
        """One Adam step on ``batch``; returns the loss (a device scalar, so steps run ahead of the host)."""
        frames = self.frames if len(batch.frames) <= self.frames else self.samples * self.window
        b = pad_batch(batch, self.samples, frames)
        self.params, self.adam, loss = _train_step(self.config)(
            self.params, self.adam, b.frames, b.windows.astype(np.int32), b.driver, b.target, b.weight, self.key,
            self.learning_rate, self.weight_decay)
        return loss

    def predict(self, data: SplitData, samples: np.ndarray | None = None) -> np.ndarray:
        """The angular stick ``(N,)`` for samples of a split (eval: no dropout)."""
        return predict(self.params, self.config, data, samples)

    def arrays(self) -> dict[str, np.ndarray]:
        """The parameters as numpy arrays (torch's names; a copy)."""
        from lad.learn.glad_jax import to_numpy

        return to_numpy(self.params)

    def load(self, arrays) -> None:
        """Take the parameters ``arrays`` (torch's names and shapes)."""
        import jax.numpy as jnp

        self.params = {k: jnp.asarray(arrays[k]) for k in self.params}

    def pretrain(self, train: SplitData, *, epochs: int, batch_size: int, learning_rate: float,
                 samples: np.ndarray) -> list[float]:
        """Multimodal pre-training of the input paths (:func:`lad.learn.multimodal.pretrain_multimodal_jax`)."""
        from lad.learn.multimodal import pretrain_multimodal_jax

        self.params, losses = pretrain_multimodal_jax(self.params, self.config, train, epochs=epochs, seed=self.seed,
                                                      batch_size=batch_size, learning_rate=learning_rate,
                                                      samples=samples)
        return losses

    def state(self) -> dict:
        """What a run records of the learner beyond the weights."""
        return {"backend": "jax", "jax_threads": self.threads, "steps": int(self.adam.step)}
