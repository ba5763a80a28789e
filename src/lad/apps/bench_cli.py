"""``lad bench``: measure the simulator, the closed loop, the data layer and inference against their budgets."""

from __future__ import annotations

import json
import re
from datetime import date
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

app = typer.Typer(help="Benchmarks against the performance budget.\n\nExample: lad bench sim --json",
                  no_args_is_help=True)

_MARK_BEGIN, _MARK_END = "<!-- bench:sim:begin -->", "<!-- bench:sim:end -->"
_MARK_BEGIN_TRIAD, _MARK_END_TRIAD = "<!-- bench:triad:begin -->", "<!-- bench:triad:end -->"
_MARK_BEGIN_DATA, _MARK_END_DATA = "<!-- bench:data:begin -->", "<!-- bench:data:end -->"
_MARK_BEGIN_DRIVER, _MARK_END_DRIVER = "<!-- bench:driver:begin -->", "<!-- bench:driver:end -->"


def sim_table(result: dict) -> Table:
    """A rich table of :func:`lad.evaluate.bench.format_report`'s rows."""
    from lad.evaluate.bench import format_report

    return _report_table(format_report(result), title="lad bench sim", title_justify="left",
                         caption="(a) peers' scene, (b) ARTA on the test course; tick rates: median (range) of the "
                                 "runs", caption_justify="left")


def sim_markdown(result: dict, command: str) -> str:
    """The benchmark as a Markdown section for docs/benchmarks.md."""
    from lad.evaluate.bench import format_report

    m = result["machine"]
    lines = [_MARK_BEGIN, f"Measured {date.today().isoformat()} with `{command}` on {m['cpu']}, "
             f"{m['cores']} cores, Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}.", "",
             f"Scene (a): {result['scene_a']['segments']} segments, {result['scene_a']['robot']}, one 720-beam "
             f"10 m scanner. Scene (b): ARTA ({result['scene_b']['scanners']} scanners, "
             f"{result['scene_b']['beams']} beams) on the `test` course ({result['scene_b']['segments']} segments).",
             *([f"Scene (c): ARTA on `{result['scene_c']['source']}` ({result['scene_c']['segments']:,} segments), "
                "one wheelchair on one core, its runs alternating with scene (b)'s."] if result.get("scene_c") else []),
             "Tick rates are the median (range) of the runs.",
             "", "| measure | unit | value | target | |", "|---|---|---:|---:|---|"]
    lines += ["| " + " | ".join(row) + " |" for row in format_report(result)]
    lines.append(_MARK_END)
    return "\n".join(lines)


def _report_table(rows, title: str, **kwargs) -> Table:
    """A bench's rows (measure, unit, value, target, verdict) as a rich table."""
    table = Table(title=title, **kwargs)
    for column in ("measure", "unit", "value", "target", ""):
        table.add_column(escape(column), justify="left" if column in ("measure", "unit") else "right")
    for row in rows:
        table.add_row(*(escape(cell) for cell in row))
    return table


def record(markdown: str, path: Path, marks: tuple[str, str] = (_MARK_BEGIN, _MARK_END)) -> None:
    """Replace the section of ``path`` between ``marks`` with ``markdown`` (or append it)."""
    text = path.read_text() if path.exists() else "# Benchmarks\n"
    pattern = re.compile(re.escape(marks[0]) + ".*?" + re.escape(marks[1]), re.S)
    text = pattern.sub(lambda _m: markdown, text) if pattern.search(text) else text.rstrip() + "\n\n" + markdown
    path.write_text(text.rstrip() + "\n")

def _record_rows(lines: list[str], rows, path: Path, marks: tuple[str, str]) -> None:
    """Record ``lines`` (the measurement's header) and a bench's rows as a Markdown table between ``marks``."""
    table = ["| measure | unit | value | target | |", "|---|---|---:|---:|---|"]
    table += ["| " + " | ".join(row) + " |" for row in rows]
    record(marks[0] + "\n" + "\n".join(lines + table) + "\n" + marks[1], path, marks)



@app.command("sim")
def sim(
    json_out: bool = typer.Option(False, "--json", help="Print the raw results as JSON instead of a table."),
    ticks: int = typer.Option(2000, help="Ticks timed for one wheelchair on one core."),
    batch: int = typer.Option(64, help="Batch size of the multi-core run."),
    batch_ticks: int = typer.Option(200, help="Ticks timed for the batch."),
    repeats: int = typer.Option(3, help="Runs of each tick measurement; the table shows median (range)."),
    course: str = typer.Option(None, help="Also time ARTA on this course (a course YAML file or a built-in name) "
                               "as scene (c), alternating run for run with the test course."),
    record_to: Path = typer.Option(None, "--record", help="Write the table into this Markdown file "
                                   "(e.g. docs/benchmarks.md), replacing the previous run's section."),
) -> None:
    """Exact lidar rays/s and simulator ticks/s in the peers' scene (a) and for ARTA on the test course (b).

    Example: lad bench sim --record docs/benchmarks.md

    Your own map: lad bench sim --course out/slam/course.yaml
    """
    from lad.evaluate.bench import bench_sim

    console = Console(stderr=True)
    with console.status("benchmarking") as status:
        result = bench_sim(ticks=ticks, batch=batch, batch_ticks=batch_ticks, repeats=repeats, course=course,
                           progress=lambda msg: status.update(f"benchmarking: {msg}"))
    if json_out:
        print(json.dumps(result, indent=2))
    else:
        Console().print(sim_table(result))
    if record_to is not None:
        options = [("--ticks", ticks, 2000), ("--batch", batch, 64), ("--batch-ticks", batch_ticks, 200),
                   ("--repeats", repeats, 3)]
        command = " ".join(["lad bench sim"] + [f"{flag} {value}" for flag, value, default in options
                                                 if value != default] + ([f"--course {course}"] if course else []))
        record(sim_markdown(result, command), record_to)
        console.print(f"recorded in {record_to}")


@app.command("triad")
def triad(
    json_out: bool = typer.Option(False, "--json", help="Print the raw results as JSON instead of a table."),
    batch: int = typer.Option(64, help="Batch size of the multi-core run."),
    lap_time: float = typer.Option(60.0, help="Seconds of simulated driving timed per run."),
    repeats: int = typer.Option(5, min=1, help="Timed laps of each batch size; the table shows median (range)."),
    course: str = typer.Option(None, help="Also time one wheelchair on this course's track 1 (a course YAML file "
                               "or a built-in name), its laps alternating with the test course's."),
    driver: str = typer.Option("driver-3", help="Every seat's driver: 'optimal', a disability (lad disability "
                               "list) or a disability file (NAME.yaml, lad disability check)."),
    record_to: Path = typer.Option(None, "--record", help="Write the table into this Markdown file."),
) -> None:
    """Closed-loop ticks/s: lidar, the disabled driver's planner and DWA, the simulated assistant, arbitration,
    safety and dynamics, for ARTA on the test course — one wheelchair on one core and a batch on all cores.

    Example: lad bench triad --record docs/benchmarks.md

    Your own map: lad bench triad --course out/slam/course.yaml

    Your own driver: lad bench triad --driver drivers/driver-7.yaml
    """
    from lad.agents.disabilities import get_disability
    from lad.evaluate.bench import bench_triad, format_triad_report
    from lad.triad.loop import OPTIMAL

    if driver != OPTIMAL:
        get_disability(driver)  # a bad name or file is refused before anything is timed
    console = Console(stderr=True)
    with console.status("benchmarking") as status:
        result = bench_triad(batch=batch, lap_time=lap_time, repeats=repeats, course=course, driver=driver,
                             progress=lambda m: status.update(f"benchmarking: {m}"))
    rows = format_triad_report(result)
    if json_out:
        print(json.dumps(result, indent=2))
    else:
        Console().print(_report_table(rows, title="lad bench triad", title_justify="left"))
    if record_to is not None:
        m = result["machine"]
        options = [("--batch", batch, 64), ("--lap-time", lap_time, 60.0), ("--repeats", repeats, 5),
                   ("--driver", driver, "driver-3")]
        command = " ".join(["lad bench triad"] + [f"{f} {v}" for f, v, d in options if v != d]
                           + ([f"--course {course}"] if course else []))
        lines = [f"Measured {date.today().isoformat()} with `{command}` on {m['cpu']}, {m['cores']} cores, "
                 f"Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}.", ""]
        _record_rows(lines, rows, record_to, (_MARK_BEGIN_TRIAD, _MARK_END_TRIAD))
        console.print(f"recorded in {record_to}")


@app.command("data")
def data(
    json_out: bool = typer.Option(False, "--json", help="Print the raw results as JSON instead of a table."),
    laps: int = typer.Option(20, min=1, help="Recorded laps the dataset is built from."),
    campaign_laps: int = typer.Option(1, min=1, help="Laps of the campaign timed with and without recording."),
    lap_time: float = typer.Option(120.0, help="Seconds after which each lap of the test course's track 1 is cut off."),
    repeats: int = typer.Option(3, min=1, help="Runs of each measurement; the table shows median (range)."),
    record_to: Path = typer.Option(None, "--record", help="Write the table into this Markdown file."),
) -> None:
    """Recording overhead of a simulated campaign (with vs without bags, same seeds) and dataset build
    samples/s on one core, against issue 4's budget (≤ 20 %, ≥ 50,000 samples/s).

    Example: lad bench data --record docs/benchmarks.md
    """
    from lad.evaluate.bench_data import bench_data, format_data_report

    console = Console(stderr=True)
    with console.status("benchmarking") as status:
        result = bench_data(laps=laps, lap_time=lap_time, campaign_laps=campaign_laps, repeats=repeats,
                            progress=lambda m: status.update(f"benchmarking: {m}"))
    rows = format_data_report(result)
    if json_out:
        print(json.dumps(result, indent=2))
    else:
        Console().print(_report_table(rows, title="lad bench data", title_justify="left",
                                      caption="median (range) of the runs", caption_justify="left"))
    if record_to is not None:
        m, c = result["machine"], result["campaign"]
        options = [("--laps", laps, 20), ("--campaign-laps", campaign_laps, 1), ("--lap-time", lap_time, 120.0),
                   ("--repeats", repeats, 3)]
        command = " ".join(["lad bench data"] + [f"{f} {v}" for f, v, d in options if v != d])
        lines = [f"Measured {date.today().isoformat()} with `{command}` on {m['cpu']}, {m['cores']} cores, "
                 f"Python {m['python']}, numpy {m['numpy']}, numba {m['numba']}, rosbags {m['rosbags']}, "
                 f"pyarrow {m['pyarrow']}.", "",
                 f"Campaign: `{c['course']}` track {c['track']}, {c['wheelchair']}, {c['driver']} with the "
                 f"{c['assistant']} assistant, {c['laps']} lap(s) cut at {c['lap_time']:g} s; the dataset from "
                 f"{result['build']['laps']} laps of the same track. Median (range) of {repeats} runs.", ""]
        _record_rows(lines, rows, record_to, (_MARK_BEGIN_DATA, _MARK_END_DATA))
        console.print(f"recorded in {record_to}")


_MARK_BEGIN_INFERENCE, _MARK_END_INFERENCE = "<!-- bench:inference:begin -->", "<!-- bench:inference:end -->"


@app.command("inference")
def inference(
    run: Path = typer.Option(None, help="A GLAD run directory (lad train --model glad); default: an untrained "
                             "GLAD of the default configuration, exported to a temporary directory."),
    ticks: int = typer.Option(2000, help="Ticks timed per run."),
    repeats: int = typer.Option(5, help="Runs; the table shows the median (range)."),
    json_out: bool = typer.Option(False, "--json", help="Print the raw results as JSON instead of a table."),
    record_to: Path = typer.Option(None, "--record", help="Write the table into this Markdown file."),
) -> None:
    """Learned-assistant time per tick for one wheelchair on one onnxruntime thread: runtime preprocessing of a
    720-channel scan and GLAD over the 20-frame window (budget: <= 0.5 ms).

    Example: lad bench inference --record docs/benchmarks.md
    """
    from lad.learn.inference_bench import bench_inference

    console = Console(stderr=True)
    with console.status("benchmarking") as status:
        result = bench_inference(run, ticks=ticks, repeats=repeats,
                                 progress=lambda m: status.update(f"benchmarking: {m}"))
    low, high = result["tick_ms_range"]
    met = "met" if result["tick_ms"] <= result["target_ms"] else "missed"
    rows = [("learned assistant tick (preprocess + onnxruntime), B=1, 1 thread", "ms",
             f"{result['tick_ms']:.3f} ({low:.3f}–{high:.3f})", "≤ 0.5", met),
            ("of which runtime preprocessing", "ms", f"{result['preprocess_ms']:.3f}", "", "")]
    if json_out:
        print(json.dumps(result, indent=2))
    else:
        Console().print(_report_table(rows, title=f"lad bench inference: {result['source']}", title_justify="left"))
    if record_to is not None:
        m = result["machine"]
        options = [("--ticks", ticks, 2000), ("--repeats", repeats, 5)]
        command = " ".join(["lad bench inference"] + ([f"--run {run}"] if run else [])
                           + [f"{f} {v}" for f, v, d in options if v != d])
        params = f" ({result['parameters']:,} parameters)" if result["parameters"] else ""
        lines = [f"Measured {date.today().isoformat()} with `{command}` on {m['cpu']}, Python {m['python']}, "
                 f"onnxruntime {m['onnxruntime']}, load average {m['load_average']} on 2 shared "
                 f"cores: {result['source']}{params}.", ""]
        _record_rows(lines, rows, record_to, (_MARK_BEGIN_INFERENCE, _MARK_END_INFERENCE))
        console.print(f"recorded in {record_to}")


def _seed_range(text: str) -> range:
    """``A:B`` (seeds A to B - 1) or a single seed ``A``."""
    from lad.core.errors import InputError

    try:
        first, _, last = text.partition(":")
        seeds = range(int(first), int(last)) if last else range(int(first), int(first) + 1)
    except ValueError:
        raise InputError("lad bench driver", "--seeds", text, "A:B (seeds A to B - 1), e.g. 20:40, or one seed") \
            from None
    if not seeds:
        raise InputError("lad bench driver", "--seeds", text, "A:B with B above A (it holds no seed)")
    return seeds


@app.command("driver")
def driver(
    seeds: str = typer.Option("20:40", help="Seeds A:B (A to B - 1): one lap of every track per seed."),
    courses: str = typer.Option("all", help="Comma-separated built-in courses, or 'all'."),
    wheelchair: str = typer.Option("arta", help="Wheelchair spec."),
    driver: str = typer.Option("optimal", help="The driver: 'optimal', a disability (lad disability list) or a "
                               "disability file (NAME.yaml, lad disability check), driving alone."),
    workers: int = typer.Option(0, min=0, help="Processes (0: the CPU count)."),
    max_lap_time: float = typer.Option(600.0, min=1.0, help="Seconds after which a lap not finished is over time."),
    json_out: bool = typer.Option(False, "--json", help="Print every lap's outcome as JSON instead of a table."),
    record_to: Path = typer.Option(None, "--record", help="Write the table into this Markdown file."),
) -> None:
    """The optimal driver (or --driver, alone) on every track of the built-in courses, one lap per seed: the laps
    that needed the instructor, touched a wall or ran out of time (issue 3 asks for none of the optimal driver's),
    per track.

    Example: lad bench driver --seeds 20:40 --record docs/benchmarks.md

    Your own driver: lad bench driver --seeds 0:5 --courses test --driver drivers/driver-7.yaml
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from lad.evaluate.driver_sweep import outcomes_as_dicts, summarise, sweep_driver
    from lad.triad.loop import TriadConfig
    from lad.world.catalogue import list_courses

    seed_range = _seed_range(seeds)
    names = [c.name for c in list_courses()] if courses == "all" else [c.strip() for c in courses.split(",") if c]
    console = Console(stderr=True)
    columns = (TextColumn("laps"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=True) as bar:
        task = bar.add_task("laps", total=None)
        outcomes = sweep_driver(names, seed_range, wheelchair=wheelchair, workers=workers or None, driver=driver,
                                config=TriadConfig(max_lap_time=max_lap_time),
                                progress=lambda done, total: bar.update(task, completed=done, total=total))
    rows = summarise(outcomes)
    if json_out:
        print(json.dumps(outcomes_as_dicts(outcomes), indent=2))
    else:
        table = Table(title=f"lad bench driver: seeds {seed_range.start}–{seed_range.stop - 1}", title_justify="left")
        for column in ("course", "track", "laps", "not clean", "interv.", "contact ticks", "over time",
                       "mean lap [s]", "max lap [s]", "seeds not clean"):
            table.add_column(escape(column), justify="left" if column in ("course", "seeds not clean") else "right",
                             no_wrap=column == "course")
        for row in rows:
            table.add_row(*_driver_cells(row))
        Console().print(table)
    if record_to is not None:
        import platform

        command = f"lad bench driver --seeds {seeds}" + (f" --courses {courses}" if courses != "all" else "") + (
            f" --wheelchair {wheelchair}" if wheelchair != "arta" else "") + (
            f" --driver {driver}" if driver != "optimal" else "") + (
            f" --max-lap-time {max_lap_time:g}" if max_lap_time != 600.0 else "")
        lines = [_MARK_BEGIN_DRIVER, f"Measured {date.today().isoformat()} with `{command}` (Python "
                 f"{platform.python_version()}). A lap is *clean* when it finishes with no instructor intervention "
                 "and no contact.", "",
                 "| course | track | laps | not clean | interventions | contact ticks | over time | mean lap [s] | "
                 "max lap [s] | seeds not clean |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
        lines += ["| " + " | ".join(_driver_cells(row)) + " |" for row in rows]
        lines.append(_MARK_END_DRIVER)
        record("\n".join(lines), record_to, (_MARK_BEGIN_DRIVER, _MARK_END_DRIVER))
        console.print(f"recorded in {record_to}")


def _driver_cells(row: dict) -> list[str]:
    """A :func:`lad.evaluate.driver_sweep.summarise` row as table cells."""
    def seconds(value: float) -> str:
        return "—" if value != value else f"{value:.1f}"

    return [str(row["course"]), str(row["track"]), str(row["laps"]), str(row["not_clean"]),
            str(row["interventions"]), str(row["contact_ticks"]), str(row["over_time"]),
            seconds(row["mean_lap_time"]), seconds(row["max_lap_time"]),
            ", ".join(map(str, row["seeds_not_clean"])) or ("" if row["course"] == "all" else "—")]


_MARK_BEGIN_TRAIN, _MARK_END_TRAIN = "<!-- bench:train:begin -->", "<!-- bench:train:end -->"


@app.command("train")
def train(
    *,
    dataset: Path = typer.Option(None, help="A LAD dataset with train and validation splits; default: record one "
                                 "(--laps laps of --lap-time s on each training course and the validation course)."),
    epochs: int = typer.Option(12, min=1, help="Epochs of every model (every path the same; 12: the full "
                               "profile's budget)."),
    seeds: int = typer.Option(10, min=1, help="Models of the seed sweep."),
    workers: int = typer.Option(2, min=1, help="Threads of the one-model runs, processes of the sweep."),
    max_train_samples: int = typer.Option(0, min=0, help="Train on at most this many samples (0: all)."),
    laps: int = typer.Option(2, min=1, help="Laps per course of the recorded dataset."),
    lap_time: float = typer.Option(120.0, min=1.0, help="Seconds of each recorded lap."),
    batch_size: int = typer.Option(None, help="Batch of the training paths (default: TrainConfig's; the "
                                   "reference loop's stays 32)."),
    run_length: int = typer.Option(None, help="Consecutive windows per run of the training paths' batches."),
    paths: str = typer.Option("reference,torch,jax", help="Comma-separated paths to time (the reference loop "
                              "always): reference, torch, jax."),
    against: Path = typer.Option(None, help="The src directory of another checkout of lad (e.g. the commit "
                                 "before a change, from git worktree): its jax path is timed too, side by side."),
    json_out: bool = typer.Option(False, "--json", help="Print the raw results as JSON instead of a table."),
    record_to: Path = typer.Option(None, "--record", help="Write the table into this Markdown file."),
) -> None:
    """GLAD training samples/s of wall time, the reference loop (torch, batches of 32 windows, each convolved
    on its own) against the training path of each backend (torch, jax: each frame convolved once per batch of
    runs of windows), in one run: one model on --workers threads and a --seeds sweep on --workers processes,
    each with its best validation loss over the same epochs (the epoch a run keeps), its loss after the last
    epoch and its peak memory; speedup = path / reference (target for the sweep: >= 3x, counted only for a
    path whose best loss is within the reference's mean + 1 sd).

    Example: lad bench train --record docs/benchmarks.md

    Only jax at batch 32: lad bench train --paths jax --batch-size 32 --run-length 8

    This code's jax path against another checkout's: lad bench train --paths jax --against ../before/src
    """
    from lad.learn.train_bench import bench_train, format_train_report

    console = Console(stderr=True)
    with console.status("benchmarking") as status:
        result = bench_train(dataset, epochs=epochs, seeds=seeds, workers=workers,
                             max_train_samples=max_train_samples, laps=laps, lap_time=lap_time,
                             batch_size=batch_size, run_length=run_length,
                             paths=tuple(p.strip() for p in paths.split(",") if p.strip()), against=against,
                             progress=lambda m: status.update(f"benchmarking: {escape(m)}"))
    rows = format_train_report(result)
    if json_out:
        print(json.dumps(result, indent=2))
    else:
        Console().print(_report_table(rows, title="lad bench train", title_justify="left"))
    if record_to is not None:
        m, d = result["machine"], result["dataset"]
        options = [("--epochs", epochs, 12), ("--seeds", seeds, 10), ("--workers", workers, 2),
                   ("--max-train-samples", max_train_samples, 0), ("--laps", laps, 2), ("--lap-time", lap_time, 120.0),
                   ("--batch-size", batch_size, None), ("--run-length", run_length, None)]
        command = " ".join(["lad bench train"] + ([f"--dataset {dataset}"] if dataset else [])
                           + [f"{f} {v:g}" for f, v, default in options if v != default]
                           + ([f"--paths {paths}"] if paths != "reference,torch,jax" else [])
                           + ([f"--against {against}"] if against else []))
        source = (f"a dataset recorded for it ({d['laps']} laps of {d['lap_time']:g} s of {', '.join(d['courses'])}; "
                  "driver-1, simulated assistant)") if d["recorded"] else f"the dataset `{d['path']}`"
        lines = [f"Measured {date.today().isoformat()} with `{command}` on {m['cpu']}, {m['cores']} cores, "
                 f"Python {m['python']}, torch {m['torch']}, jax {m['jax']}, load average {m['load_average'][0]} "
                 f"at the start and {m['load_average'][1]} at the end (a machine shared with other work).", "",
                 f"On {source}: {d['train_samples']:,} training samples, {d['validation_samples']:,} validation "
                 f"samples, {result['epochs']} epoch(s) per model. Samples/s = training samples x epochs x models "
                 "/ wall seconds, the per-epoch validation included (each path in fresh worker processes, after a "
                 "warm-up that loads the data and compiles jax's step); validation losses are mean ± sd over the "
                 "sweep's seeds, the best over the epochs (the epoch a run keeps) and after the last; a path "
                 "learns as well as the reference when its mean best loss is at most the reference's mean + 1 sd; "
                 "peak memory is a sweep worker's ru_maxrss.", ""]
        _record_rows(lines, rows, record_to, (_MARK_BEGIN_TRAIN, _MARK_END_TRAIN))
        console.print(f"recorded in {record_to}")


_MARK_BEGIN_MEMORY, _MARK_END_MEMORY = "<!-- bench:memory:begin -->", "<!-- bench:memory:end -->"


# Runs argv in a grandchild forked from this small interpreter, not from the caller: Linux keeps a process's
# peak resident set across exec, so a child forked from a large process (a test runner, a notebook) would report
# the caller's size. Prints "exit code, ru_maxrss [KiB]" of the grandchild.
_PEAK_WRAPPER = """import os, sys
pid = os.fork()
if pid == 0:
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        os.execvp(sys.argv[1], sys.argv[1:])
    finally:
        os._exit(127)
_, status, usage = os.wait4(pid, 0)
print(os.waitstatus_to_exitcode(status), usage.ru_maxrss)
"""


def peak_rss(argv: list[str]) -> tuple[int, float, float]:
    """Run ``argv`` to its end: ``(exit code, peak resident set size [MB], wall seconds)`` (Linux: the
    process's ``ru_maxrss`` from ``wait4``, measured in a process of its own; see ``_PEAK_WRAPPER``)."""
    import subprocess
    import sys
    import time

    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", _PEAK_WRAPPER, *argv], capture_output=True, text=True, check=False)
    code, kib = done.stdout.split()[-2:]
    return int(code), int(kib) * 1024 / 1e6, time.perf_counter() - start


@app.command("memory")
def memory(
    course: str = typer.Option(..., help="A course YAML file (e.g. from lad world slam-building) or a built-in "
                               "name."),
    lap_time: float = typer.Option(30.0, help="Seconds of the lap lad drive drives."),
    budget: float = typer.Option(600.0, help="[MB] the peak each command must stay under."),
    record_to: Path = typer.Option(None, "--record", help="Write the table into this Markdown file."),
) -> None:
    """Peak memory (resident set size) of `lad world check COURSE` and a one-lap `lad drive` on it, each in a
    process of its own.

    Example: lad world slam-building --out out/slam --goals 12 && lad bench memory --course out/slam/course.yaml
    """
    import sys
    import tempfile

    console = Console(stderr=True)
    lad = [sys.executable, "-m", "lad.apps.cli"]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        commands = [("lad world check", lad + ["world", "check", course]),
                    ("lad drive, 1 lap", lad + ["drive", "--course", course, "--laps", "1", "--max-lap-time",
                                                str(lap_time), "--out", tmp])]
        for label, argv in commands:
            with console.status(f"benchmarking: {label}"):
                code, mb, seconds = peak_rss(argv)
            if code != 0:
                raise typer.Exit(code)
            rows.append((f"{label} ({seconds:.0f} s)", "MB peak RSS", f"{mb:,.0f}", f"≤ {budget:,.0f}",
                         "met" if mb <= budget else "MISSED"))
    Console().print(_report_table(rows, title=f"lad bench memory: {course}", title_justify="left"))
    if record_to is not None:
        import os

        lines = [f"Measured {date.today().isoformat()} with `lad bench memory --course {course}`, load average "
                 f"{os.getloadavg()[0]:.1f}.", ""]
        _record_rows(lines, rows, record_to, (_MARK_BEGIN_MEMORY, _MARK_END_MEMORY))
        console.print(f"recorded in {record_to}")
