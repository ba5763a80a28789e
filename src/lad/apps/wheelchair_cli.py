"""``lad wheelchair``: list, show and export the wheelchair specs.

Errors (unknown names, malformed YAML) are raised as :mod:`lad.core.errors` types; the root CLI prints them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from lad.sim.spec import WheelchairSpec, get_spec, list_specs, spec_to_yaml
from lad.sim.urdf import wheelchair_urdf

app = typer.Typer(
    help="Wheelchair specs: presets, their details and URDF models.\n\nExample: lad wheelchair list",
    no_args_is_help=True,
    add_completion=False,
)

NameArgument = Annotated[str, typer.Argument(
    help="A preset name (see `lad wheelchair list`) or the path of a YAML spec.")]
OutOption = Annotated[Path | None, typer.Option(
    "--out", "-o", help="Write the URDF to this file instead of stdout.")]


def _scanner_summary(spec: WheelchairSpec) -> str:
    lines = [f"{s.name}: {math.degrees(s.fov):g}° / {s.range_max:g} m" for s in spec.scanners]
    return "\n".join(lines) or "none"


@app.command("list")
def list_command() -> None:
    """List the built-in wheelchair presets with their size, speeds and scanners.

    Example: lad wheelchair list
    """
    table = Table(title="Wheelchair presets")
    for column in ("name", "size L×W [m]", "max fwd / rev [m/s]", "max turn [rad/s]", "scanners"):
        table.add_column(escape(column))
    for name in list_specs():
        spec = get_spec(name)
        size = f"{spec.length:.2f} × {spec.width:.2f}"
        speeds = f"{spec.max_linear_speed:g} / {spec.max_reverse_speed:g}"
        table.add_row(spec.name, size, speeds, f"{spec.max_angular_speed:g}", _scanner_summary(spec))
    Console().print(table)


@app.command("show")
def show_command(name: NameArgument) -> None:
    """Print a wheelchair spec as YAML, with its derived sizes.

    Example: lad wheelchair show arta
    """
    spec = get_spec(name)
    derived = (f"# length {spec.length:.3f} m, width {spec.width:.3f} m, inscribed radius "
               f"{spec.inscribed_radius:.3f} m, circumscribed radius {spec.circumscribed_radius:.3f} m\n")
    typer.echo(derived + spec_to_yaml(spec), nl=False)


@app.command("urdf")
def urdf_command(
    name: NameArgument,
    out: OutOption = None,
) -> None:
    """Generate the URDF robot model of a wheelchair (body, drive wheels, casters, scanner frames).

    Example: lad wheelchair urdf arta --out arta.urdf
    """
    text = wheelchair_urdf(get_spec(name))
    if out is None:
        typer.echo(text, nl=False)
    else:
        out.write_text(text, encoding="utf-8")
        typer.echo(f"wrote {out}", err=True)
