"""``lad disability``: list the built-in disabilities and draw their distortion maps.

Errors (unknown names, malformed levels) are raised as :mod:`lad.core.errors` types; the root CLI prints them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from lad.agents.disabilities import component_summary, get_disability, list_disabilities
from lad.agents.disability import distortion_map
from lad.core.errors import InputError

app = typer.Typer(
    help="Simulated hand-control disabilities: the catalogue and their distortion maps.\n\n"
         "Example: lad disability show driver-1 --out driver-1.png",
    no_args_is_help=True,
    add_completion=False,
)

NameArgument = Annotated[str, typer.Argument(help="A disability name (see `lad disability list`).")]
OutOption = Annotated[Path | None, typer.Option("--out", "-o", help="Write the distortion map to this PNG file.")]
LevelOption = Annotated[list[str] | None, typer.Option(
    "--level", "-l", help="A component's gain as NAME=VALUE (1 = as configured, 0 = off); repeatable.")]


def _parse_levels(items: list[str] | None) -> dict[str, float]:
    levels: dict[str, float] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        try:
            gain = float(value)
        except ValueError:
            gain = None
        if not sep or not name or gain is None or not np.isfinite(gain) or gain < 0:
            raise InputError("lad disability show", "--level", item, "NAME=VALUE with a gain ≥ 0, e.g. perlin=0.5")
        levels[name] = gain
    return levels


def _max_offset(name: str) -> float:
    return float(np.max(np.abs(distortion_map(get_disability(name), 101))))


@app.command("list")
def list_command() -> None:
    """List the built-in disabilities with their description, components and largest angular offset.

    Example: lad disability list
    """
    table = Table(title="Disabilities")
    for column in ("name", "description", "components (in order)", "max |map offset|"):
        table.add_column(escape(column))
    for name in list_disabilities():
        disability = get_disability(name)
        components = "\n".join(component_summary(c, omit_defaults=True) for c in disability.components)
        table.add_row(name, disability.description, components, f"{_max_offset(name):.2f}")
    Console().print(table)


@app.command("show")
def show_command(
    name: NameArgument,
    out: OutOption = None,
    level: LevelOption = None,
    samples: Annotated[int, typer.Option("--samples", "-n", min=11, max=1001,
                                         help="Samples per axis of the map.")] = 201,
    dpi: Annotated[int, typer.Option(min=30, max=600, help="Resolution of the PNG.")] = 120,
) -> None:
    """Describe a disability and, with --out, draw its distortion map over the joystick square (fig. 5.3).

    Example: lad disability show driver-2 --out driver-2.png --level perlin=0.5
    """
    disability = get_disability(name)
    levels = _parse_levels(level)
    offsets = distortion_map(disability, samples, levels=levels)
    typer.echo(f"{disability.name}: {disability.description}")
    for k, component in enumerate(disability.components):
        gain = levels.get(component.name, 1.0)
        typer.echo(f"  {k + 1}. [{component.name}, level {gain:g}] {component_summary(component)}")
    typer.echo(f"  angular offset over the joystick square: min {offsets.min():+.3f}, max {offsets.max():+.3f}, "
               f"mean |offset| {np.mean(np.abs(offsets)):.3f}")
    if out is not None:
        from lad.evaluate.disability_plots import save_distortion_png  # matplotlib only when drawing

        save_distortion_png(disability, out, n=samples, levels=levels, dpi=dpi)
        typer.echo(f"wrote {out}", err=True)
