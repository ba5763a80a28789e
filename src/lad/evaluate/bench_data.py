"""Benchmarks of the data layer (``lad bench data``), against issue 4's budget.

- **(a) recording overhead**: a small simulated campaign (``lad.data.recording.run_campaign``) driven without and
  with recording, same cells and seeds, one after the other; overhead = (with − without) / without of the whole
  campaign's wall time. The manifest's own split (``record_seconds / drive_seconds`` of the run with recording)
  is reported beside it: it times the recording alone, so it is less exposed to other processes; so is the
  overhead of the fastest runs (the least disturbed by them). The pairs alternate their order.
- **(b) dataset build**: ``build_dataset`` on demonstrations read from ``laps`` recorded bags (reading is timed
  apart), on one core: numba limited to one thread and pyarrow to one CPU and one I/O thread.

Each measurement runs ``repeats`` times after a warm-up; reports give the median and every run.
"""

from __future__ import annotations

import json
import platform
import shutil
import tempfile
import time
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

import numba as nb
import numpy as np

from lad.evaluate.bench import cpu_name, met_text

TARGETS = {"recording_overhead": 0.20, "build_samples_per_second": 50_000}


def _median(values: list[float]) -> float:
    return float(np.median(values))


@contextmanager
def one_core():
    """numba on one thread, pyarrow on one CPU thread and one I/O thread, restored afterwards."""
    import pyarrow as pa

    threads, cpus, io = nb.get_num_threads(), pa.cpu_count(), pa.io_thread_count()
    nb.set_num_threads(1)
    pa.set_cpu_count(1)
    pa.set_io_thread_count(1)
    try:
        yield
    finally:
        nb.set_num_threads(threads)
        pa.set_cpu_count(cpus)
        pa.set_io_thread_count(io)


def measure_recording(campaign, *, repeats: int, workdir: Path) -> dict:
    """Campaign wall time without and with recording, ``repeats`` pairs after one warm-up pair."""
    from lad.data.recording import run_campaign

    def timed(record: bool, name: str) -> tuple[float, dict]:
        out = workdir / name
        start = time.perf_counter()
        manifest = run_campaign(campaign, out, record=record)
        elapsed = time.perf_counter() - start
        result = json.loads(manifest.read_text())
        shutil.rmtree(out)
        return elapsed, result

    timed(False, "warm-a")  # numba compiled, planner caches filled
    timed(True, "warm-b")
    runs = []
    for k in range(repeats):
        if k % 2:  # alternate the order, so a drift in the machine's load does not favour one side
            with_, manifest = timed(True, f"with-{k}")
            without, _ = timed(False, f"without-{k}")
        else:
            without, _ = timed(False, f"without-{k}")
            with_, manifest = timed(True, f"with-{k}")
        ticks = sum(e["ticks"] for e in manifest["bags"])
        runs.append({"without_seconds": without, "with_seconds": with_, "overhead": (with_ - without) / without,
                     "drive_seconds": manifest["drive_seconds"], "record_seconds": manifest["record_seconds"],
                     "record_share": manifest["record_seconds"] / manifest["drive_seconds"], "ticks": ticks,
                     "record_ticks_per_second": ticks / max(manifest["record_seconds"], 1e-9)})
    overheads = sorted(r["overhead"] for r in runs)
    fastest_without, fastest_with = min(r["without_seconds"] for r in runs), min(r["with_seconds"] for r in runs)
    shares = sorted(r["record_share"] for r in runs)
    return {"runs": runs, "overhead": _median(overheads), "overhead_runs": overheads,
            "overhead_of_fastest": (fastest_with - fastest_without) / fastest_without,
            "record_share": _median(shares), "record_share_runs": shares,
            "ticks": runs[0]["ticks"], "bags": len(manifest["bags"]),
            "record_ticks_per_second": _median([r["record_ticks_per_second"] for r in runs])}


def measure_build(campaign, *, repeats: int, workdir: Path) -> dict:
    """Record ``campaign`` once, read its bags, then build the dataset ``repeats`` times on one core."""
    from lad.data.bag_reader import read_demonstration
    from lad.data.dataset import SplitRule, build_dataset
    from lad.data.recording import run_campaign

    out = workdir / "bags"
    manifest = json.loads(run_campaign(campaign, out).read_text())
    bags = [out / e["bag"] for e in manifest["bags"]]
    read_demonstration(bags[0])  # rosbags builds its deserialisers on first use
    start = time.perf_counter()
    demos = [read_demonstration(bag) for bag in bags]
    read_seconds = time.perf_counter() - start
    rule = SplitRule(train=tuple(sorted({d.course for d in demos})))
    runs = []
    with one_core():
        build_dataset(demos, workdir / "warm", splits=rule)  # numba kernels loaded
        for k in range(repeats):
            start = time.perf_counter()
            root = build_dataset(demos, workdir / f"ds-{k}", splits=rule)
            runs.append(time.perf_counter() - start)
    info = json.loads((root / "meta/info.json").read_text())
    samples = int(info["total_frames"])
    rates = sorted(samples / s for s in runs)
    return {"laps": len(bags), "samples": samples, "seconds_runs": sorted(runs),
            "samples_per_second": _median(rates), "samples_per_second_runs": rates,
            "read_seconds": read_seconds, "read_samples_per_second": samples / read_seconds,
            "dataset_mb": sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) / 1e6}


def bench_data(*, laps: int = 20, lap_time: float = 120.0, campaign_laps: int = 1, repeats: int = 3,
               progress: Callable[[str], None] | None = None) -> dict:
    """The data benchmark: (a) a campaign of ``campaign_laps`` laps of the ``test`` course's track 1 (ARTA,
    driver-3, simulated assistant, cut at ``lap_time`` [s]) with and without recording; (b) a dataset built from
    ``laps`` recorded laps of the same track. Returns a JSON-ready dict (see :func:`format_data_report`)."""
    from importlib.metadata import version

    from lad.data.recording import Campaign

    say = progress or (lambda _msg: None)
    small = Campaign(courses=("test",), tracks=(1,), drivers=("driver-3",), assistants=("simulated",),
                     laps=campaign_laps, max_lap_time=lap_time)
    many = Campaign(courses=("test",), tracks=(1,), drivers=("driver-3",), assistants=("simulated",), laps=laps,
                    max_lap_time=lap_time, seed=1)
    workdir = Path(tempfile.mkdtemp(prefix="lad-bench-data-"))
    try:
        say("recording: a campaign without and with bags")
        recording = measure_recording(small, repeats=repeats, workdir=workdir)
        say(f"dataset: recording {laps} laps, then building on one core")
        build = measure_build(many, repeats=repeats, workdir=workdir)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    return {"machine": {"cpu": cpu_name(), "cores": nb.config.NUMBA_NUM_THREADS,
                        "python": platform.python_version(), "numpy": np.__version__, "numba": nb.__version__,
                        "rosbags": version("rosbags"), "pyarrow": version("pyarrow")},
            "campaign": {"course": "test", "track": 1, "wheelchair": "arta", "driver": "driver-3",
                         "assistant": "simulated", "laps": campaign_laps, "lap_time": lap_time},
            "recording": recording, "build": build, "targets": dict(TARGETS)}


def format_data_report(result: dict) -> list[tuple[str, str, str, str, str]]:
    """Rows ``(measure, unit, value, target, verdict)``: medians, with the range of the runs in brackets."""
    rec, build, targets = result["recording"], result["build"], result["targets"]
    c = result["campaign"]

    def span(values, fmt):
        return f" ({fmt(values[0])}–{fmt(values[-1])})" if len(values) > 1 else ""

    pct = lambda v: f"{100 * v:.0f} %"  # noqa: E731
    rate = lambda v: f"{v:,.0f}"  # noqa: E731
    limit = targets["recording_overhead"]
    return [
        (f"campaign ({c['laps']} lap, {rec['ticks']:,} ticks): with ÷ without recording − 1", "overhead",
         pct(rec["overhead"]) + span(rec["overhead_runs"], pct), f"≤ {pct(limit)}",
         met_text(rec["overhead"] <= limit)),
        ("campaign: fastest run with ÷ fastest run without − 1", "overhead", pct(rec["overhead_of_fastest"]),
         "", ""),
        ("recording alone ÷ driving, same run (manifest seconds)", "overhead",
         pct(rec["record_share"]) + span(rec["record_share_runs"], pct), "", ""),
        ("recording rate", "ticks/s", rate(rec["record_ticks_per_second"]), "", ""),
        (f"dataset build, {build['laps']} laps = {build['samples']:,} samples, 1 core", "samples/s",
         rate(build["samples_per_second"]) + span(build["samples_per_second_runs"], rate),
         f"≥ {rate(targets['build_samples_per_second'])}",
         met_text(build["samples_per_second"] >= targets["build_samples_per_second"])),
        ("reading those bags into demonstrations (rosbags)", "samples/s", rate(build["read_samples_per_second"]),
         "", ""),
        ("dataset size", "MB", f"{build['dataset_mb']:.1f}", "", ""),
    ]
