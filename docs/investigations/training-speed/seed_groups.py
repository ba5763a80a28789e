"""CPU seconds per GLAD model at equal epochs: one seed trained by ``train_glad`` (the campaign's path) against
k seeds trained together by ``jax.vmap`` of the same compiled step over stacked parameters and Adam states.

Each seed keeps its own initial weights (numpy stream ``[seed, 1]``), its own order of batches
(``default_rng(seed)``) and its own dropout key, as ``train_glad`` draws them; the validation split is predicted
after every epoch for all k at once (a vmapped prediction), and every seed's weights are copied to the host after
every epoch (what early stopping keeps). A seed whose epoch has one batch fewer than the others is masked for
that step (its parameters and Adam state are kept). One thread, after a warm-up that compiles both programs (as a
campaign worker has after its first job); process CPU time of the training only (no final scoring, no files).

Usage (from a checkout, with the repository's environment)::

    PYTHONPATH=src python docs/investigations/training-speed/seed_groups.py K EPOCHS [DATASET]

``K = 1`` runs ``train_glad`` itself; ``K = 1v`` runs the vmapped loop with one seed (the loop's own cost). It
prints one JSON line: CPU s per model and each seed's validation loss after every epoch. DATASET defaults to
the ``lad`` experiment's driver-1 dataset of the full profile run of 2026-12-24 (18,300 training and 6,100
validation samples).
"""

import json
import sys
import time

from lad.learn.backend_jax import PREDICT_BATCH, _predict, _train_step, configure_threads

configure_threads(1)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from lad.learn.batches import epoch_batches, frame_capacity, gather, pad_batch  # noqa: E402
from lad.learn.glad_config import GladConfig  # noqa: E402
from lad.learn.glad_jax import adam_init, init_params  # noqa: E402
from lad.learn.inputs import load_training_data  # noqa: E402
from lad.learn.train import TrainConfig, make_learner, score, train_glad  # noqa: E402

DATASET = "/work/runs/q28/out/jobs/ae994b29f7ed1aa63f3f/dataset"
SEEDS = [3803414933, 4156683555, 3903142519, 2583353664, 1062611388,  # the full profile's training seeds
         3193206879, 1513982395, 1646395955, 829711576, 1976308212]  # of lad: driver-1, replicates 0-9

arg, epochs = sys.argv[1], int(sys.argv[2])
data = load_training_data(sys.argv[3] if len(sys.argv) > 3 else DATASET)
train, val = data.split("train"), data.split("validation")
config, k = GladConfig(), int(arg.rstrip("v"))
seeds = SEEDS[:k]
train_glad(data, None, train_config=TrainConfig(max_epochs=1, patience=1, max_train_samples=64, threads=1),
           score_splits=False)  # compiles the step of 640 frames (64 scattered samples)

if arg == "1":
    warm = make_learner(config, TrainConfig(threads=1), channels=data.channels, window=data.window)
    float(warm.step(gather(train, np.arange(32))))  # ... and of 108 (a run of consecutive samples), as lad bench
    warm.predict(val)  # train's warm-up does
    start = time.process_time()
    result = train_glad(data, None, train_config=TrainConfig(max_epochs=epochs, patience=epochs, seed=seeds[0],
                                                              threads=1), score_splits=False)
    cpu = time.process_time() - start
    print(json.dumps({"k": arg, "epochs": epochs, "cpu_s_per_model": round(cpu, 2),
                      "validation": [[round(row["validation"], 6) for row in result.history]]}))
    sys.exit()

frames = frame_capacity(32, 8, data.window)
step = _train_step(config)


def masked_step(params, adam, active, *batch):
    new_params, new_adam, loss = step(params, adam, *batch)
    keep = lambda new, old: jnp.where(active, new, old)  # noqa: E731
    return jax.tree.map(keep, new_params, params), jax.tree.map(keep, new_adam, adam), loss


vstep = jax.jit(jax.vmap(masked_step, in_axes=(0,) * 9 + (None, None)))
predict_one = _predict(config)
vpredict = jax.jit(jax.vmap(predict_one, in_axes=(0, None, None, None)))
learning_rate, weight_decay = np.float32(1e-3), np.float32(0.0)


def predict_all(params) -> np.ndarray:
    out = np.empty((k, len(val)), np.float32)
    capacity = PREDICT_BATCH + data.window - 1
    for first in range(0, len(val), PREDICT_BATCH):
        chunk = np.arange(first, min(first + PREDICT_BATCH, len(val)))
        b = gather(val, chunk)
        b = pad_batch(b, PREDICT_BATCH, -(-len(b.frames) // capacity) * capacity)
        out[:, chunk] = np.asarray(vpredict(params, b.frames, b.windows.astype(np.int32), b.driver))[:, :len(chunk)]
    return out


def train_together(n_epochs: int, samples: np.ndarray) -> list[list[float]]:
    stack = lambda *arrays: jnp.stack(arrays)  # noqa: E731
    params = jax.tree.map(stack, *[{name: jnp.asarray(v) for name, v in init_params(
        config, data.channels, np.random.default_rng([seed, 1])).items()} for seed in seeds])
    adam = jax.tree.map(stack, *[adam_init({name: v[0] for name, v in params.items()}) for _ in seeds])
    keys = jnp.stack([jax.random.key(seed) for seed in seeds])
    rngs = [np.random.default_rng(seed) for seed in seeds]
    history: list[list[float]] = [[] for _ in seeds]
    for _ in range(n_epochs):
        epoch = [epoch_batches(samples, rng, batch_size=32, run_length=8) for rng in rngs]
        for i in range(max(len(batches) for batches in epoch)):
            active = np.array([i < len(batches) for batches in epoch])
            padded = [pad_batch(gather(train, batches[min(i, len(batches) - 1)], train.weight), 32, frames)
                      for batches in epoch]
            f, w, d, t, wt = (np.stack(part) for part in zip(*padded, strict=True))
            params, adam, _ = vstep(params, adam, active, f, w.astype(np.int32), d, t, wt, keys, learning_rate,
                                    weight_decay)
        prediction = predict_all(params)
        for s in range(k):
            history[s].append(round(score(prediction[s], val)["weighted_mse"], 6))
        jax.tree.map(np.asarray, params)  # the host copy of the weights that early stopping keeps
    return history


train_together(1, np.arange(320))  # compiles the vmapped step and prediction
start = time.process_time()
history = train_together(epochs, np.arange(len(train)))
cpu = time.process_time() - start
print(json.dumps({"k": arg, "epochs": epochs, "cpu_s_per_model": round(cpu / k, 2), "validation": history}))
