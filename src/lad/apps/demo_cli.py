"""``lad demo``: the main job on its embedded defaults (what ``make demo`` runs)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.progress import Progress


def demo(out: Path = typer.Option(Path("out/demo"), help="Directory for the pictures."),
         ticks: int = typer.Option(1000, help="Ticks timed per single-core benchmark run.")) -> None:
    """Draw every built-in course to a PNG and print the simulator benchmark.

    Example: lad demo --out out/demo
    """
    from lad.apps.bench_cli import sim_table
    from lad.evaluate.bench import bench_sim
    from lad.evaluate.plots import save_course_png
    from lad.world.catalogue import get_course, list_courses

    console = Console()
    out.mkdir(parents=True, exist_ok=True)
    names = [entry.name if hasattr(entry, "name") else entry for entry in list_courses()]
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("drawing courses", total=len(names))
        for name in names:
            path = out / f"{name}.png"
            save_course_png(get_course(name), path)
            console.print(f"course {name:<18} → {path}")
            progress.advance(task)
    with console.status("benchmarking the simulator") as status:
        result = bench_sim(ticks=ticks, progress=lambda msg: status.update(f"benchmarking: {msg}"))
    console.print(sim_table(result))
