"""CPU ms per seed and step of GLAD's compiled training step: the step ``train_glad`` runs (k = 1) against
``jax.vmap`` of it over k stacked seeds, each seed with its own weights and batches, on real batches (4 runs of 8
windows) of the full profile's ``lad`` driver-1 dataset; one thread, 149 steps per repeat, three repeats.

Usage: ``PYTHONPATH=src python docs/investigations/training-speed/step_groups.py K [K ...]`` (e.g. ``1 2 5 10``);
one JSON line per K. Run the Ks of a comparison in one process, alternating between processes.
"""

import json
import sys
import time

from lad.learn.backend_jax import _train_step, configure_threads

configure_threads(1)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

from lad.learn.batches import epoch_batches, frame_capacity, gather, pad_batch  # noqa: E402
from lad.learn.glad_config import GladConfig  # noqa: E402
from lad.learn.glad_jax import adam_init, init_params  # noqa: E402
from lad.learn.inputs import load_training_data  # noqa: E402

DATASET = "/work/runs/q28/out/jobs/ae994b29f7ed1aa63f3f/dataset"
STEPS = 150

data = load_training_data(DATASET)
train = data.split("train")
config, frames = GladConfig(), frame_capacity(32, 8, 20)
step = _train_step(config)
vstep = jax.jit(jax.vmap(step, in_axes=(0,) * 8 + (None, None)))
learning_rate, weight_decay = np.float32(1e-3), np.float32(0.0)


def batches(seed: int) -> list:
    rng, out = np.random.default_rng(seed), []
    while len(out) < STEPS:
        for chunk in epoch_batches(np.arange(len(train)), rng, batch_size=32, run_length=8):
            if len(chunk) == 32:
                out.append(pad_batch(gather(train, chunk, train.weight), 32, frames))
    return out[:STEPS]


for k in (int(a) for a in sys.argv[1:]):
    per_seed = [batches(s) for s in range(k)]
    params = [{n: jnp.asarray(v) for n, v in init_params(config, data.channels, np.random.default_rng([s, 1])).items()}
              for s in range(k)]
    keys = [jax.random.key(s) for s in range(k)]
    if k == 1:
        p, a = params[0], adam_init(params[0])

        def run(p, a, i, per_seed=per_seed, keys=keys):
            b = per_seed[0][i]
            return step(p, a, b.frames, b.windows.astype(np.int32), b.driver, b.target, b.weight, keys[0],
                        learning_rate, weight_decay)
    else:
        p = jax.tree.map(lambda *x: jnp.stack(x), *params)
        a = jax.tree.map(lambda *x: jnp.stack(x), *[adam_init(q) for q in params])
        stacked_keys = jnp.stack(keys)
        stacked = [[np.stack(part) for part in zip(*[per_seed[s][i] for s in range(k)], strict=True)]
                   for i in range(STEPS)]

        def run(p, a, i, stacked=stacked, stacked_keys=stacked_keys):
            f, w, d, t, wt = stacked[i]
            return vstep(p, a, f, w.astype(np.int32), d, t, wt, stacked_keys, learning_rate, weight_decay)
    start = time.process_time()
    p, a, loss = run(p, a, 0)
    jax.block_until_ready(loss)
    compile_s = time.process_time() - start
    repeats = []
    for _ in range(3):
        start = time.process_time()
        for i in range(1, STEPS):
            p, a, loss = run(p, a, i)
        jax.block_until_ready(loss)
        repeats.append(round((time.process_time() - start) / (STEPS - 1) / k * 1e3, 3))
    print(json.dumps({"k": k, "compile_cpu_s": round(compile_s, 1), "ms_per_seed_step": repeats}), flush=True)
