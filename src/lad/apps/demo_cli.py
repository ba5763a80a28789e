"""``lad demo``: what ``make demo`` shows — the built-in courses as pictures, then ``lad reproduce --profile
quick`` (the thesis' experiments at a small documented size, a few minutes on two cores)."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.progress import Progress


def demo(out: Path = typer.Option(Path("out/demo"), help="Directory for the course pictures and the run."),
         profile: str = typer.Option("quick", help="The lad reproduce profile to run (quick | tiny | full)."),
         workers: int = typer.Option(None, min=1, help="Processes (default: all cores).")) -> None:
    """Draw every built-in course to OUT/courses/*.png, then run `lad reproduce --profile quick --out
    OUT/reproduce` and print where its report is.

    Example: lad demo --out out/demo
    """
    from lad.apps.reproduce_cli import reproduce_profile
    from lad.evaluate.plots import save_course_png
    from lad.world.catalogue import get_course, list_courses

    console = Console()
    courses = out / "courses"
    courses.mkdir(parents=True, exist_ok=True)
    names = [entry.name if hasattr(entry, "name") else entry for entry in list_courses()]
    with Progress(console=console, transient=True) as progress:
        task = progress.add_task("drawing courses", total=len(names))
        for name in names:
            save_course_png(get_course(name), courses / f"{name}.png")
            progress.advance(task)
    console.print(f"{len(names)} courses drawn: {courses}/*.png")
    reproduce_profile(profile, out / "reproduce", workers=workers, console=console)
