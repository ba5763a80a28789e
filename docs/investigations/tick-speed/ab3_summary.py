"""Summary of ab3.sh's output files: per side the medians (range) of every lap, wall and per CPU second, and per
pair of sides the ratio of their medians round by round. Usage: python ab3_summary.py FILE..."""
import json
import statistics
import sys

laps, rounds, loads = {}, {}, {}
for path in sys.argv[1:]:
    for line in open(path):
        parts = line.split(" ", 3)
        if len(parts) < 4:
            continue
        side, r, _, record = parts
        d = json.loads(record)
        laps.setdefault(side, {"wall": [], "cpu": []})
        laps[side]["wall"] += d["ticks_per_second_runs"]
        laps[side]["cpu"] += d["ticks_per_cpu_second_runs"]
        rounds.setdefault((path, int(r)), {})[side] = (d["ticks_per_second"], d["ticks_per_cpu_second"])
        loads.setdefault(side, []).append(d["load_average"][0])
for side, v in laps.items():
    w, c = v["wall"], v["cpu"]
    print(f"{side}: n={len(w)} laps, wall {statistics.median(w):.0f} ({min(w):.0f}-{max(w):.0f}), per CPU s "
          f"{statistics.median(c):.0f} ({min(c):.0f}-{max(c):.0f}), load {min(loads[side]):.1f}-{max(loads[side]):.1f}")
for a, b in (("tick2", "parent"), ("tick2", "base"), ("parent", "base")):
    rw = [x[a][0] / x[b][0] for x in rounds.values() if a in x and b in x]
    rc = [x[a][1] / x[b][1] for x in rounds.values() if a in x and b in x]
    print(f"{a}/{b} per round (n={len(rw)}): wall median {statistics.median(rw):.3f} ({min(rw):.2f}-{max(rw):.2f}), "
          f"per CPU s median {statistics.median(rc):.3f} ({min(rc):.2f}-{max(rc):.2f}), "
          f"{a} ahead per CPU s in {sum(r > 1 for r in rc)}")
