"""Per-call times of the DWA's compute and the driver's bookkeeping kernel (and of a trivial kernel given the same
arguments: the hand-over alone) on the benchmark lap's last observation; best of 7 x 2,000 calls. Run once per side,
alternating: ``PYTHONPATH=src python kern.py`` from each side's tree (the old signature or the record arrays)."""
import json
import timeit

import numba as nb

nb.set_num_threads(1)
import numpy as np  # noqa: E402  (after the thread count)

import lad.agents.optimal_driver as od  # noqa: E402
from lad.evaluate.bench import triad_lap  # noqa: E402

captured = {}
original = od.OptimalDriver.act


def act(self, observation, active=None):
    captured["driver"], captured["observation"], captured["active"] = self, observation, active
    return original(self, observation, active)


od.OptimalDriver.act = act
triad_lap(batch=1, lap_time=5.0)()
d, o, a = captured["driver"], captured["observation"], captured["active"]
active = np.ones(1, bool) if a is None else np.asarray(a, bool)
outputs = (np.empty((1, 2)), np.empty(1, np.int8), np.empty(1, bool), np.empty(1, bool))
if hasattr(d, "_kernel_state"):  # the tuples of arrays
    records = (d._kernel_state, d._kernel_params)
else:  # the record arrays
    records = (d.state, d._dwa.table, d.kernel_params, d._grid)
args = (o.poses, o.velocities, active, o.contact, *outputs, *records)
paths = [r.path if r.path is not None else d.goals[b:b + 1, :2] for b, r in enumerate(d._replanners)]


@nb.njit
def trivial(*x):
    return True


def per_call(f, number=2000):
    f()
    return min(timeit.repeat(f, number=number, repeat=7)) / number * 1e6


def bookkeeping():
    return od._bookkeeping(*args)


def compute():
    return d.controller.compute(o.poses, o.velocities, paths, d.goals, out=d._dwa)


def handover():
    return trivial(*args)


print(json.dumps({"bookkeeping": round(per_call(bookkeeping), 2), "dwa_compute": round(per_call(compute), 2),
                  "trivial_kernel_bookkeeping_args": round(per_call(handover), 2)}))
