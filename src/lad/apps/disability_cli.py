"""``lad disability``: the built-in disabilities and disability files: list, check, show, generate, measure.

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

from lad.agents.disabilities import component_summary, driver_label, get_disability, list_disabilities
from lad.agents.disability import distortion_map
from lad.agents.disability_yaml import is_disability_file, read_disability_file
from lad.core.errors import InputError

app = typer.Typer(
    help="Simulated hand-control disabilities: the catalogue, disability files (NAME.yaml) and generated "
         "ones.\n\nExample: lad disability show driver-1 --out driver-1.png",
    no_args_is_help=True,
    add_completion=False,
)

NameArgument = Annotated[str, typer.Argument(help="A disability name (see `lad disability list`) or a disability "
                                                  "file (NAME.yaml).")]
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


def _describe(name: str, levels: dict[str, float] | None = None, samples: int = 201) -> None:
    """Print a disability's name, description, scale and origin (a file's), components and map offsets."""
    from lad.agents.disabilities import catalogue_scale

    disability = get_disability(name)
    levels = levels or {}
    offsets = distortion_map(disability, samples, levels=levels)
    typer.echo(f"{disability.name}: {disability.description}")
    typer.echo(f"  amplitude scale {catalogue_scale(name):g} on its character (components below are scaled)")
    if is_disability_file(name):
        origin = read_disability_file(name).origin
        if origin:
            typer.echo("  origin: " + ", ".join(f"{k}={v}" for k, v in origin.items()))
    for k, component in enumerate(disability.components):
        gain = levels.get(component.name, 1.0)
        typer.echo(f"  {k + 1}. [{component.name}, level {gain:g}] {component_summary(component)}")
    typer.echo(f"  angular offset over the joystick square: min {offsets.min():+.3f}, max {offsets.max():+.3f}, "
               f"mean |offset| {np.mean(np.abs(offsets)):.3f}")


@app.command("check")
def check_command(
    file: Annotated[Path, typer.Argument(help="A disability file (NAME.yaml).")],
) -> None:
    """Check a disability file: every field, kind and parameter (exits 2 naming the first bad one).

    The format: name, description, optional scale (amplitude factor, default 1), components (a list of
    {kind: perlin | noise | right-turn | tremor, parameter: value}) and an optional free-form origin.

    Example: lad disability check my-driver.yaml
    """
    if not is_disability_file(file):
        raise InputError("lad disability check", "FILE", str(file), "a disability file ending in .yaml or .yml")
    _describe(str(file))
    typer.echo(f"{file}: a valid disability file; drive it with lad drive --driver {file}")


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

    A file, e.g. a generated one: lad disability show my-driver.yaml --out my-driver.png
    """
    disability = get_disability(name)
    levels = _parse_levels(level)
    _describe(name, levels, samples)
    if out is not None:
        from lad.evaluate.disability_plots import save_distortion_png  # matplotlib only when drawing

        save_distortion_png(disability, out, n=samples, levels=levels, dpi=dpi)
        typer.echo(f"wrote {out}", err=True)


LapsOption = Annotated[int, typer.Option("--laps", "-n", min=1, max=50,
                                         help="Laps per track, driven side by side in one run (as lad drive).")]
SeedOption = Annotated[int, typer.Option("--seed", min=0, help="The runs' seed: the same seed gives the same "
                                                               "laps.")]
CapOption = Annotated[float, typer.Option("--cap-factor", min=1.01, max=20.0,
                                          help="A lap still running at this many times the optimal driver's lap "
                                               "time (same track, same seed) is censored there.")]
WorkersOption = Annotated[int, typer.Option("--workers", "-w", min=1, help="Worker processes (one track each).")]
JsonOption = Annotated[bool, typer.Option("--json", help="Print the results as JSON instead of a table.")]


def _courses(text: str, default: list[str]) -> list[str]:
    from lad.evaluate.severity import check_courses

    return check_courses(default if text == "default" else [c.strip() for c in text.split(",") if c.strip()])


def _lap_bar(console: Console):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=console, transient=True)


def _severity_table(rows: list[dict], title: str) -> Table:
    table = Table(title=title, title_justify="left")
    for column in ("course", "laps", "censored", "ratio", "lap time [s]", "optimal [s]", "interventions/lap",
                   "escape fraction"):
        table.add_column(escape(column), justify="left" if column == "course" else "right")

    def cell(stat: dict, digits: str) -> str:
        return f"{stat['mean']:{digits}} ± {stat['std']:{digits}}"

    for row in rows:
        table.add_row(row["course"], str(row["n"]), str(row["censored"]), cell(row["ratio"], ".2f"),
                      cell(row["lap_time"], ".0f"), cell(row["optimal_time"], ".0f"),
                      cell(row["interventions"], ".2f"), cell(row["escape_fraction"], ".3f"))
    return table


def _severity_markdown(results: dict[str, list[dict]], command: str) -> str:
    lines = [f"Measured with `{command}`: mean ± sample std over n laps; a lap still running at the cap is counted "
             "at the cap (censored).", "",
             "| driver | severity ratio | interventions / lap | escape fraction | n | censored |",
             "|---|---:|---:|---:|---:|---:|"]
    for name, rows in results.items():
        row = rows[-1]
        lines.append(f"| {name} | {row['ratio']['mean']:.2f} ± {row['ratio']['std']:.2f} | "
                     f"{row['interventions']['mean']:.2f} ± {row['interventions']['std']:.2f} | "
                     f"{row['escape_fraction']['mean']:.3f} ± {row['escape_fraction']['std']:.3f} | {row['n']} | "
                     f"{row['censored']} |")
    return "\n".join(lines) + "\n"


@app.command("severity")
def severity_command(
    names: Annotated[list[str], typer.Argument(help="Disability names (see `lad disability list`), or 'all'.")],
    laps: LapsOption = 3,
    seed: SeedOption = 0,
    courses: Annotated[str, typer.Option(help="Comma-separated training/validation courses, or 'default' (all "
                                              "of them; never the test course).")] = "default",
    cap_factor: CapOption = 4.0,
    workers: WorkersOption = 2,
    json_out: JsonOption = False,
    markdown: Annotated[bool, typer.Option("--markdown", help="Also print one row per disability as a markdown "
                                                              "table (for the docs).")] = False,
) -> None:
    """Measure disabilities' severity: unassisted laps beside the optimal driver's on the same tracks and seed.

    Per course and overall: the lap time ÷ the optimal driver's (the severity ratio), instructor interventions
    per lap and the fraction of time in escape sequences, mean ± sample std over n laps. Each track of the
    training and validation courses is one run of --laps wheelchairs (ARTA, no assistant) side by side, beside
    the optimal driver's run with the same seed (driven once for all the disabilities named). A lap still
    running at the cap (--cap-factor × the track's optimal lap time) counts with the cap as its lap time
    (censored), never dropped.

    Example: lad disability severity driver-1 --laps 3

    The whole catalogue, as a markdown table: lad disability severity all --laps 2 --markdown
    """
    import json
    import shlex
    import sys

    from lad.evaluate.severity import (
        laps_as_dicts,
        measure_severity,
        optimal_lap_times,
        severity_courses,
        summarise_severity,
    )

    chosen_names = list_disabilities() if names == ["all"] else names
    disabilities = [get_disability(name) for name in chosen_names]
    chosen = _courses(courses, severity_courses())
    console = Console(stderr=json_out)
    measured: dict[str, list] = {}
    with _lap_bar(console) as bar:
        task = bar.add_task("optimal driver's laps", total=None)
        optimal = optimal_lap_times(chosen, laps, seed, workers=workers,
                                    progress=lambda done, total: bar.update(task, completed=done, total=total))
        for disability in disabilities:
            bar.update(task, description=f"{disability.name}'s laps", completed=0)
            measured[disability.name] = measure_severity(
                disability, chosen, laps, seed, cap_factor=cap_factor, optimal_times=optimal, workers=workers,
                progress=lambda done, total: bar.update(task, completed=done, total=total))
    results = {name: summarise_severity(found) for name, found in measured.items()}
    if json_out:
        typer.echo(json.dumps({"courses": chosen, "laps_per_track": laps, "seed": seed, "cap_factor": cap_factor,
                               "disabilities": {name: {"rows": results[name], "laps": laps_as_dicts(found)}
                                                for name, found in measured.items()}}, indent=2))
        return
    for name, rows in results.items():
        console.print(_severity_table(rows, f"{name}: severity, {laps} lap(s) per track, seed {seed}, mean ± std; "
                                            f"laps capped at {cap_factor:g}× the track's optimal lap time "
                                            "(censored there)"))
    if markdown:
        command = "lad disability severity " + " ".join(shlex.quote(a) for a in sys.argv[3:]) \
            if sys.argv[1:3] == ["disability", "severity"] else f"lad disability severity {' '.join(names)}"
        typer.echo(_severity_markdown(results, command))


def _component_values(component) -> dict:
    import dataclasses

    values = {"kind": type(component).__name__}
    for f in dataclasses.fields(component):
        if f.init and f.name != "table_size":
            value = getattr(component, f.name)
            values[f.name] = float(value) if isinstance(value, float) else value
    return values


@app.command("calibrate")
def calibrate_command(
    name: NameArgument,
    ratio: Annotated[float, typer.Option("--ratio", "-r", help="The severity ratio to reach: unassisted lap time "
                                                               "÷ the optimal driver's, > 1.")],
    laps: LapsOption = 2,
    seed: SeedOption = 0,
    courses: Annotated[str, typer.Option(help="Comma-separated training/validation courses, or 'default' (the "
                                              "training courses).")] = "default",
    cap_factor: CapOption = 4.0,
    tolerance: Annotated[float, typer.Option(min=0.001, max=0.5, help="Stop within this fraction of the "
                                                                      "ratio.")] = 0.03,
    max_evaluations: Annotated[int, typer.Option(min=1, max=40, help="At most this many severity "
                                                                     "measurements.")] = 10,
    initial_scale: Annotated[float | None, typer.Option(min=0.001, max=16.0, help="The first scale tried "
                                                        "(default: the catalogue's).")] = None,
    workers: WorkersOption = 2,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="The YAML file to write (default: "
                                                                 "out/calibration/NAME.yaml).")] = None,
) -> None:
    """Scale a disability's amplitudes (one factor on all of them) until its severity ratio reaches --ratio.

    Which components and which direction (the driver's character) stay; the scale multiplies the character
    at scale 1 (the catalogue ships each driver at a scale of its own, the search starts there). Every step
    measures the same laps as `lad disability severity` on the training courses (the optimal laps once).
    Writes the calibrated components, the scale, the ratio reached, n and the command to a YAML file and prints
    it; to ship it, put the scale in lad.agents.disabilities.CATALOGUE_SCALES.

    Example: lad disability calibrate driver-1 --ratio 2.0 --laps 2
    """
    import shlex
    import sys

    import yaml

    from lad.agents.disabilities import catalogue_scale, get_character
    from lad.evaluate.severity import summarise_severity, training_courses
    from lad.evaluate.severity_calibration import calibrate

    character = get_character(name)
    if not ratio > 1.0:
        raise InputError("lad disability calibrate", "--ratio", ratio,
                         "a severity ratio > 1 (1 is the optimal driver's lap time), e.g. 2.0")
    chosen = _courses(courses, training_courses())
    console = Console(stderr=True)
    with _lap_bar(console) as bar:
        task = bar.add_task(f"{name}: optimal laps", total=None)

        def on_step(step) -> None:
            console.print(f"  scale {step.scale:.4g} → ratio {step.ratio:.3f}")
            bar.update(task, description=f"{name}: laps at the next scale", completed=0)

        result = calibrate(character, ratio, chosen, laps, seed, cap_factor=cap_factor, tolerance=tolerance,
                           max_evaluations=max_evaluations, initial_scale=initial_scale or catalogue_scale(name),
                           workers=workers,
                           on_laps=lambda done, total: bar.update(task, completed=done, total=total),
                           on_step=on_step)
    search = result.search
    overall = summarise_severity(result.laps)[-1]
    command = "lad disability calibrate " + " ".join(shlex.quote(a) for a in sys.argv[3:]) \
        if sys.argv[1:3] == ["disability", "calibrate"] else \
        f"lad disability calibrate {name} --ratio {ratio:g} --laps {laps} --seed {seed}"
    document = {
        "disability": name, "description": character.description,
        "scale": round(search.scale, 6), "catalogue_scale": catalogue_scale(name),
        "target_ratio": ratio, "ratio": round(search.ratio, 4), "ratio_std": round(overall["ratio"]["std"], 4),
        "converged": search.converged, "tolerance": tolerance, "n": overall["n"], "censored": overall["censored"],
        "interventions_per_lap": round(overall["interventions"]["mean"], 3),
        "escape_fraction": round(overall["escape_fraction"]["mean"], 4),
        "courses": chosen, "laps_per_track": laps, "seed": seed, "cap_factor": cap_factor, "command": command,
        "components": [_component_values(c) for c in result.disability.components],
        "steps": [{"scale": round(s.scale, 6), "ratio": round(s.ratio, 4)} for s in search.steps],
    }
    text = yaml.safe_dump(document, sort_keys=False, allow_unicode=True)
    path = out or Path("out/calibration") / f"{driver_label(name)}.yaml"  # (never a file's own path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    typer.echo(text, nl=False)
    verdict = "reached" if search.converged else f"NOT reached within {tolerance:g} (closest shown)"
    console.print(f"{name}: ratio {ratio:g} {verdict}: scale {search.scale:.4g} → {search.ratio:.3f} "
                  f"± {overall['ratio']['std']:.3f} over {overall['n']} laps; wrote {path}")


@app.command("generate")
def generate_command(
    seed: Annotated[int, typer.Option("--seed", min=0, help="The draw's seed: the same seed (and kinds) gives the "
                                                            "same driver.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="The disability file to write (NAME.yaml).")],
    severity: Annotated[float | None, typer.Option("--severity", help="Calibrate the amplitude scale to this "
                                                   "severity ratio (unassisted lap time ÷ the optimal driver's, "
                                                   "e.g. 2.0), measured as lad disability calibrate does; "
                                                   "default: scale 1, no laps driven.")] = None,
    kinds: Annotated[str, typer.Option(help="Comma-separated component kinds to draw from: perlin, noise, "
                                            "right-turn, tremor.")] = "perlin,noise,right-turn,tremor",
    name: Annotated[str | None, typer.Option(help="The driver's name (default: generated-SEED).")] = None,
    laps: LapsOption = 2,
    courses: Annotated[str, typer.Option(help="With --severity: comma-separated training/validation courses, or "
                                              "'default' (the training courses).")] = "default",
    cap_factor: CapOption = 4.0,
    tolerance: Annotated[float, typer.Option(min=0.001, max=0.5, help="With --severity: stop within this "
                                                                      "fraction of the ratio.")] = 0.05,
    max_evaluations: Annotated[int, typer.Option(min=1, max=40, help="With --severity: at most this many "
                                                                     "severity measurements.")] = 8,
    workers: WorkersOption = 2,
) -> None:
    """Draw a random disability (a valid composite of the chosen kinds) and write it as a disability file.

    With --severity R its one amplitude scale is searched, as lad disability calibrate does, until its
    unassisted laps on the training courses (seed 0, as the catalogue's were calibrated) take R times the
    optimal driver's; the file records the ratio reached, n and the search in its origin.

    Example: lad disability generate --seed 7 --severity 2.0 --out gen-7.yaml

    No laps, scale 1: lad disability generate --seed 7 --kinds perlin,noise --out gen-7.yaml
    """
    from lad.agents.disability_generator import check_kinds, generate_character
    from lad.agents.disability_yaml import save_disability

    if not is_disability_file(out):
        raise InputError("lad disability generate", "--out", str(out), "a file name ending in .yaml or .yml")
    chosen = check_kinds([k.strip() for k in kinds.split(",") if k.strip()], "lad disability generate --kinds")
    character = generate_character(seed, kinds=chosen, name=name)
    origin: dict = {"generator": "lad disability generate", "seed": seed, "kinds": list(chosen)}
    scale = 1.0
    if severity is not None:
        from lad.evaluate.severity import summarise_severity, training_courses
        from lad.evaluate.severity_calibration import calibrate

        if not severity > 1.0:
            raise InputError("lad disability generate", "--severity", severity,
                             "a severity ratio > 1 (1 is the optimal driver's lap time), e.g. 2.0")
        chosen_courses = _courses(courses, training_courses())
        console = Console(stderr=True)
        with _lap_bar(console) as bar:
            task = bar.add_task(f"{character.name}: optimal laps", total=None)

            def on_step(step) -> None:
                console.print(f"  scale {step.scale:.4g} → ratio {step.ratio:.3f}")
                bar.update(task, description=f"{character.name}: laps at the next scale", completed=0)

            result = calibrate(character, severity, chosen_courses, laps, 0, cap_factor=cap_factor,
                               tolerance=tolerance, max_evaluations=max_evaluations, initial_scale=0.6,
                               workers=workers, on_laps=lambda done, total: bar.update(task, completed=done,
                                                                                       total=total),
                               on_step=on_step)
        overall = summarise_severity(result.laps)[-1]
        scale = round(result.search.scale, 6)
        origin["calibration"] = {
            "target_ratio": severity, "ratio": round(result.search.ratio, 4),
            "ratio_std": round(overall["ratio"]["std"], 4), "n": overall["n"], "censored": overall["censored"],
            "converged": result.search.converged, "tolerance": tolerance, "courses": chosen_courses,
            "laps_per_track": laps, "lap_seed": 0, "cap_factor": cap_factor,
            "steps": [{"scale": round(s.scale, 6), "ratio": round(s.ratio, 4)} for s in result.search.steps]}
    save_disability(out, character, scale=scale, origin=origin)
    _describe(str(out))
    verdict = ""
    if severity is not None:
        c = origin["calibration"]
        verdict = (f"; severity {c['ratio']:.3f} ± {c['ratio_std']:.3f} over {c['n']} laps (target {severity:g}"
                   f"{'' if c['converged'] else ', NOT reached within the tolerance: closest shown'})")
    typer.echo(f"wrote {out}{verdict}", err=True)
