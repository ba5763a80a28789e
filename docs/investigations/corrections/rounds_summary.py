"""The rounds of a corrections run in one table per experiment: per driver and round, the metrics improved over
the unassisted driver (one-sided Welch, p < 0.05, with each metric's p), the model the round accepted and the
closed-loop scores on the validation course that chose it, the burden on the test course, and the last round
against round 0 (each metric's means and the p that the last round is worse).

    python docs/investigations/corrections/rounds_summary.py RUN [EXPERIMENT ...]

e.g. ``python docs/investigations/corrections/rounds_summary.py /work/runs/corrections4/out corrections
corrections-remote`` (the experiments' tables in ``RUN/results``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pyarrow.parquet as pq

from lad.evaluate.metrics import METRICS

SHORT = {"lap_time": "lap", "path_distance": "path", "escape_fraction": "escape", "interventions": "interv."}


def rows(results: Path, name: str, stem: str) -> list[dict]:
    return pq.read_table(results / f"{name}-{stem}.parquet").to_pylist()


def main() -> None:
    run = Path(sys.argv[1])
    results = run / "results"
    names = sys.argv[2:] or sorted({p.name[:-len("-rounds.parquet")] for p in results.glob("*-rounds.parquet")})
    for name in names:
        rounds = rows(results, name, "rounds")
        targets = rows(results, name, "targets")
        drivers = sorted({r["driver"] for r in rounds})
        print(f"\n{name} ({rounds[0]['demonstrator']} demonstrator)\n")
        print("| driver | round | improved (p per metric: " + ", ".join(SHORT[m] for m in METRICS)
              + ") | model | kept previous | score previous | best retrained | burden [fraction] | takeovers/min |")
        print("|---|---:|---|---|---|---:|---:|---:|---:|")
        for driver in drivers:
            claims = rows(results, name, driver)
            for r in (r for r in rounds if r["driver"] == driver):
                k = r["round"]
                mine = {c["metric"]: c for c in claims if c["assistant"] == f"LAD r{k}"}
                ps = ", ".join(f"{mine[m]['welch_p']:.2g}" for m in METRICS)
                improved = sum(mine[m]["significant"] for m in METRICS)

                def score(v):
                    return "—" if v is None else f"{v:.3f}"

                print(f"| {driver} | {k} | {improved}/4 ({ps}) | r{r['model_round']} s{r['model_seed']} | "
                      f"{'—' if not k else ('yes' if r['kept_previous'] else 'no')} | "
                      f"{score(r['validation_score_previous'])} | {score(r['validation_score_best_retrained'])} | "
                      f"{r['burden_takeover_s'] / r['burden_driven_s']:.3f} | {r['burden_per_minute'] or 0:.2f} |")
        last = max(r["round"] for r in rounds)
        print(f"\nround {last} against round 0 (means; p that round {last} is worse)\n")
        print("| driver | " + " | ".join(SHORT[m] for m in METRICS) + " | worse |")
        print("|---|" + "---|" * (len(METRICS) + 1))
        for driver in drivers:
            mine = {t["metric"]: t for t in targets if t["driver"] == driver}
            p_worse = {m: mine[m]["last_worse_welch_p"] for m in METRICS}
            cells = [f"{mine[m]['round_0_mean']:.3g} → {mine[m][f'round_{last}_mean']:.3g} "
                     f"(p {float('nan') if p_worse[m] is None else p_worse[m]:.2g})" for m in METRICS]
            worse = [SHORT[m] for m in METRICS if mine[m]["last_worse"]]
            print(f"| {driver} | " + " | ".join(cells) + f" | {', '.join(worse) or 'none'} |")


if __name__ == "__main__":
    main()
