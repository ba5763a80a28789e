"""One process: a warm-up lap, then N timed 60 s laps of the benchmark triad (B=1, 1 thread); prints JSON."""
import json
import os
import sys

import numba as nb

nb.set_num_threads(1)
from lad.evaluate.bench import triad_lap  # noqa: E402  (after the thread count)

lap = triad_lap(batch=1, lap_time=60.0)
lap()
out = []
for _ in range(int(sys.argv[1]) if len(sys.argv) > 1 else 4):
    ticks, wall, cpu, _ = lap()
    out.append((ticks / wall, ticks / cpu, os.getloadavg()[0]))
print(json.dumps(out))
