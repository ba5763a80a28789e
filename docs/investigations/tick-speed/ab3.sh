#!/bin/bash
# Side by side: lad bench triad on base (caa9ea8, /work/wt/base), parent (/tmp/tick2/parent: git archive of main before
# this branch) and tick2 (/tmp/tick2/copy: git archive of the branch), numba caches warm; the order rotated per round.
# usage: ab3.sh ROUNDS OUTFILE
rounds=$1; out=$2
for r in $(seq 1 $rounds); do
  case $((r % 3)) in 1) order="base parent tick2";; 2) order="tick2 base parent";; 0) order="parent tick2 base";; esac
  for side in $order; do
    case $side in base) d=/work/wt/base;; parent) d=/tmp/tick2/parent;; tick2) d=/tmp/tick2/copy;; esac
    j=$(cd $d && NUMBA_NUM_THREADS=1 PYTHONPATH=src timeout 900 /work/main/.venv/bin/lad bench triad --batch 2 --repeats 5 --json 2>/dev/null)
    echo "$side $r $(date +%H:%M:%S) $(echo "$j" | python3 -c 'import json,sys; d=json.load(sys.stdin); o=d["single"]; print(json.dumps({k: o[k] for k in ("ticks_per_second","ticks_per_second_runs","ticks_per_cpu_second","ticks_per_cpu_second_runs","load_average") if k in o}))' 2>&1)" >> $out
  done
done
echo finished >> $out
