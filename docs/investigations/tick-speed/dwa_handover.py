"""The DWA kernel called with an empty batch (hand-over and set-up alone) and a trivial kernel with its arguments."""
import timeit

import numba as nb
import numpy as np

nb.set_num_threads(1)
import lad.control.dwa as dwa_mod  # noqa: E402  (after the thread count)
from lad.control.dwa import DWAResult  # noqa: E402
from lad.control.rollout import dwa_batch  # noqa: E402
from lad.evaluate.bench import triad_lap  # noqa: E402

cap = {}
orig = dwa_mod.DWAController.compute


def compute(self, *a, **k):
    cap["c"] = self
    return orig(self, *a, **k)


dwa_mod.DWAController.compute = compute
lap = triad_lap(batch=1, lap_time=5.0)
lap()
c = cap["c"]
r = DWAResult.empty(0, c._weights, c.config.critic_names)
e3, e2 = np.zeros((0, 3)), np.zeros((0, 2))
args = (e3, e2, np.zeros((1, 2)), np.array([0, 1]), e3, c._grid, c._limits, c._params, c._critics, r.commands, r.status,
        r.cost, r.critic_costs, r.clearance, r.distance_to_goal, r.admissible, r.mode, r.rollouts)
dwa_batch(*args)


def T(f):
    return min(timeit.repeat(f, number=20000, repeat=7)) / 20000 * 1e6


print("dwa_batch B=0 (dispatch + set-up)", T(lambda: dwa_batch(*args)))
@nb.njit
def same_args(poses, velocities, path_xy, path_start, goals, grid, limits, params, critics, commands, status, cost,
              critic_costs, clearance, remaining, admissible, mode, rollouts):
    return -1
same_args(*args)
print("trivial kernel, same args", T(lambda: same_args(*args)))
@nb.njit
def no_records(poses, velocities, path_xy, path_start, goals, grid, limits, commands, status, cost,
              critic_costs, clearance, remaining, admissible, mode, rollouts):
    return -1
a2 = args[:7] + args[9:]
no_records(*a2)
print("trivial kernel, without the two record arrays", T(lambda: no_records(*a2)))
@nb.njit
def only_records(params, critics):
    return -1
only_records(c._params, c._critics)
print("trivial kernel, the two record arrays", T(lambda: only_records(c._params, c._critics)))
print("critics dtype fields", len(c._critics.dtype.names), "params fields", len(c._params.dtype.names))
