"""Side by side: one process per side per round, alternating, each a warm-up lap and N timed 60 s laps of the
benchmark lap (lapbench.py); prints each round, the medians (range) per side and saves every lap to ab_PID.json.

Usage: python ab.py ROUNDS LAPS main=/path/to/worktree tick=/path/to/copy  (each side's src/ is put on PYTHONPATH)
"""
import json
import os
import statistics
import subprocess
import sys

sides = dict(arg.split("=", 1) for arg in sys.argv[3:])  # name=worktree
rounds, laps = int(sys.argv[1]), sys.argv[2]
res = {k: [] for k in sides}
for r in range(rounds):
    order = list(sides) if r % 2 == 0 else list(sides)[::-1]
    for name in order:
        env = dict(os.environ, NUMBA_NUM_THREADS="1", PYTHONPATH=os.path.join(sides[name], "src"))
        bench = os.path.join(os.path.dirname(os.path.abspath(__file__)), "lapbench.py")
        out = subprocess.run([sys.executable, bench, laps], cwd=sides[name], env=env, capture_output=True, text=True,
                             timeout=900)
        runs = json.loads(out.stdout.strip().splitlines()[-1])
        res[name] += runs
        print(r, name, [(round(a), round(b), round(c, 1)) for a, b, c in runs], flush=True)
for name, runs in res.items():
    wall = [a for a, _, _ in runs]
    cpu = [b for _, b, _ in runs]
    load = [c for _, _, c in runs]
    print(f"{name}: n={len(runs)} wall {statistics.median(wall):.0f} ({min(wall):.0f}-{max(wall):.0f}) "
          f"cpu {statistics.median(cpu):.0f} ({min(cpu):.0f}-{max(cpu):.0f}) load {min(load):.1f}-{max(load):.1f}")
json.dump(res, open(f"ab_{os.getpid()}.json", "w"))
print("saved", f"ab_{os.getpid()}.json")
