"""Median per-tick wall time of each stage of lad.triad.stages.step and of every numba kernel called from Python
(the medians keep preempted ticks out), over N 60 s benchmark laps after a warm-up lap.

Usage: PYTHONPATH=src NUMBA_NUM_THREADS=1 python stage_times.py N [1: time the kernels too | 0: stages only]
"""
import collections
import statistics
import sys
import time

import numba as nb
from numba.core.registry import CPUDispatcher

nb.set_num_threads(1)
from lad.evaluate.bench import triad_lap  # noqa: E402  (after the thread count)

lap = triad_lap(batch=1, lap_time=60.0)
lap()
clock = time.perf_counter_ns
samples = collections.defaultdict(list)
cur = collections.Counter()
mods = [m for m in list(sys.modules.values()) if getattr(m, "__name__", "").startswith("lad.")]
wrapped = {}
KERN = bool(int(sys.argv[2])) if len(sys.argv) > 2 else True


def timed_kernel(f, key):
    def w(*a, **k):
        t = clock()
        r = f(*a, **k)
        cur[key] += clock() - t
        return r
    return w


if KERN:
    for m in mods:
        for name, obj in list(vars(m).items()):
            if isinstance(obj, CPUDispatcher):
                key = "k:" + obj.py_func.__module__.replace("lad.", "") + "." + obj.py_func.__name__
                if key not in wrapped:
                    wrapped[key] = timed_kernel(obj, key)
                setattr(m, name, wrapped[key])
import lad.triad.lap as ss  # noqa: E402  (after the kernels are wrapped)
import lad.triad.stages as st  # noqa: E402
import lad.triad.trace as tr  # noqa: E402


def wrapfn(mod, name, key, top=False):
    f = getattr(mod, name)

    def w(*a, **k):
        t = clock()
        r = f(*a, **k)
        d = clock() - t
        if top:
            samples[key].append(d)
            for kk, v in cur.items():
                samples[kk].append(v)
            cur.clear()
        else:
            cur[key] += d
        return r
    setattr(mod, name, w)


for name in ["observe", "drive", "impair", "assist", "arbitrate", "filter", "look", "advance", "instruct"]:
    wrapfn(st, name, "s:" + name)
wrapfn(tr.TraceRecorder, "record_values", "s:record_values")
wrapfn(ss, "step", "s:step", top=True)
for _ in range(int(sys.argv[1]) if len(sys.argv) > 1 else 3):
    lap()
n = len(samples["s:step"])
rows = sorted(((statistics.median(v + [0] * (n - len(v))), statistics.mean(v) * len(v) / n, k)
               for k, v in samples.items()), reverse=True)
for med, mean, k in rows:
    print(f"  {k:50s} median {med/1e3:7.2f} us  mean {mean/1e3:7.2f} us")
