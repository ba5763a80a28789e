"""``lad world``: list, draw, generate, check and export courses.

Errors from bad input (:class:`lad.core.errors.LadError`) propagate to the root command, which prints them in
one line and exits with status 2.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import typer
import yaml
from rich.console import Console
from rich.markup import escape
from rich.table import Table

app = typer.Typer(
    name="world",
    help="Courses: maps, numbered goals and tracks.\n\nExample: lad world list",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _console() -> Console:
    return Console(width=200)


@app.command("list")
def list_cmd() -> None:
    """List the built-in courses (generating each once to count its segments).

    Example: lad world list
    """
    from lad.world.catalogue import get_course, list_courses

    table = Table(title="built-in courses")
    for column in ("name", "role", "generator", "size [m]", "goals", "tracks", "segments", "description"):
        table.add_column(escape(column), overflow="fold")
    for entry in list_courses():
        course = get_course(entry.name)
        w, h = entry.size_m
        table.add_row(entry.name, entry.role, f"{entry.generator} (seed {entry.seed})", f"{w:g} x {h:g}",
                      str(len(course.goals)), str(len(course.tracks)), str(len(course.segments)), entry.description)
    _console().print(table)


@app.command("show")
def show_cmd(
    name: str = typer.Argument(..., help="A built-in course name, a course YAML file or a bare map_server "
                                         "MAP.yaml."),
    out: Path = typer.Option(Path("course.png"), "--out", "-o", help="PNG file to write."),
    dpi: int = typer.Option(150, help="Resolution of the picture [dots per inch]."),
    tracks: bool = typer.Option(True, help="Draw the tracks."),
    labels: bool = typer.Option(True, help="Write the goals' labels."),
) -> None:
    """Draw a course (obstacles, goals, tracks, scale) to a PNG and print a summary.

    Example: lad world show test --out test.png

    A SLAM map as it is: lad world show maps/lab.yaml --out lab.png
    """
    from lad.evaluate.plots import save_course_png
    from lad.world.catalogue import get_course

    course = get_course(name)
    path = save_course_png(course, out, dpi=dpi, tracks=tracks, labels=labels)
    console = _console()
    w, h = course.grid.size_m
    console.print(f"[bold]{course.name}[/bold]: {course.description}")
    console.print(f"  map {w:g} x {h:g} m ({course.map_source.kind}), {len(course.segments)} segments, "
                  f"{len(course.goals)} goals, {len(course.tracks)} tracks")
    from lad.evaluate.plots import grey_free_of

    grey = grey_free_of(course)
    if grey is not None and grey.any():
        console.print(f"  {int(grey.sum())} cells ({grey.sum() * course.grid.resolution ** 2:.0f} m²) are unknown grey "
                      "that the map's free_thresh counts as free (pale amber in the picture; lad world goals avoids "
                      "them)")
    for tid, track in course.tracks.items():
        legs = course.leg_lengths(tid)
        console.print(f"  track {tid}: {list(track)}  ({legs.sum():.0f} m straight-line, {legs.mean():.1f} m per leg)")
    console.print(f"wrote {path}")


@app.command("export")
def export_cmd(
    name: str = typer.Argument(..., help="A built-in course name, a course YAML file or a bare map_server "
                                         "MAP.yaml."),
    directory: Path = typer.Argument(..., help="Directory to write into (created if missing)."),
    as_name: str = typer.Option(None, "--name", help="File stem to use instead of the course's name."),
) -> None:
    """Export a course as a ROS map_server map (NAME.yaml + NAME.pgm) and NAME.course.yaml referencing it.

    Example: lad world export test out/maps
    """
    from lad.world.catalogue import get_course
    from lad.world.course import export_course

    paths = export_course(get_course(name), directory, as_name)
    console = _console()
    for kind, path in paths.items():
        console.print(f"{kind:>6}: {path}")


@app.command("generate")
def generate_cmd(
    kind: str = typer.Argument(..., help="Generator: corridor_rooms, open_office, hallway_loop, cluttered_room, "
                                         "apartment."),
    out: Path = typer.Argument(..., help="Course YAML file to write."),
    seed: int = typer.Option(0, help="Random seed (same seed, same course)."),
    name: str = typer.Option(None, help="Course name (default: the file's stem)."),
    description: str = typer.Option("", help="One line describing the course."),
    param: list[str] = typer.Option([], "--set", help="Generator parameter as KEY=VALUE (repeatable), "
                                                       "e.g. --set width=24."),
) -> None:
    """Generate a new course file: a procedural map, its goals and one track through every goal.

    Example: lad world generate corridor_rooms my_course.yaml --seed 3 --set width=24
    """
    from lad.core.errors import CourseError
    from lad.world.course import course_from_layout, save_course
    from lad.world.generator import generate

    params = {}
    for item in param:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise CourseError("--set", "--set", item, "KEY=VALUE, e.g. width=24")
        params[key.strip()] = yaml.safe_load(value)
    start = time.perf_counter()
    layout = generate(kind, seed, source=f"lad world generate {kind}", **params)
    course = course_from_layout(layout, name=name or out.name.split(".")[0], description=description)
    save_course(course, out)
    _console().print(f"wrote {out}: {len(course.segments)} segments, {len(course.goals)} goals "
                     f"({time.perf_counter() - start:.1f} s)")


@app.command("slam-building")
def slam_building_cmd(
    out: Path = typer.Option(..., "--out", "-o", help="Directory for NAME.pgm and NAME.yaml (and course.yaml)."),
    seed: int = typer.Option(0, min=0, help="Seed of the drawing: the same seed, the same map."),
    width: float = typer.Option(96.0, help="The building's width [m], at least 20 (96 m at 0.05 m with its 2 m "
                                "margins: 2,000 pixels)."),
    height: float = typer.Option(96.0, help="The building's height [m], at least 17.8."),
    resolution: float = typer.Option(0.05, help="Metres per pixel."),
    goals: int = typer.Option(None, "--goals", "-n", help="Also place N goals and two tracks with lad world "
                              "goals' rule, written to course.yaml beside the map."),
    wheelchair: str = typer.Option("arta", help="Wheelchair spec (name or YAML file) whose footprint the goals "
                                   "must fit."),
    name: str = typer.Option("map", help="The map files' stem."),
) -> None:
    """Draw a SLAM-like map — a procedural building, grey and noisy as gmapping's or map_saver's — as a bare
    map_server map (NAME.pgm + NAME.yaml, nav2's thresholds), as a SLAM tool writes it.

    With --goals N, goals are placed on it as lad world goals places them and a course.yaml that loads the map
    (traced as a user's own map is) is written beside it.

    Example: lad world slam-building --out out/slam --goals 12 && lad bench sim --course out/slam/course.yaml

    Example: lad world slam-building --out out/maps --width 24 --height 20 && lad world show out/maps/map.yaml
    """
    from lad.world.slam_map import SlamBuildingParams, write_slam_map

    start = time.perf_counter()
    params = SlamBuildingParams(width=width, height=height, resolution=resolution)
    map_path = write_slam_map(out, params, seed=seed, name=name)
    console = _console()
    if goals is None:
        from lad.world.course_yaml import course_from_map

        course = course_from_map(map_path)
        h, w = course.grid.shape
        console.print(f"wrote {map_path} and {map_path.with_suffix('.pgm').name}: {w} x {h} pixels, "
                      f"{len(course.segments):,} segments ({time.perf_counter() - start:.1f} s); place goals with "
                      f"lad world goals {map_path} --count 8 --out {out / 'course.yaml'}")
        return
    from lad.sim.spec_yaml import get_spec
    from lad.world.catalogue import get_course
    from lad.world.course import save_course
    from lad.world.goal_placement import place_goals

    footprint = get_spec(wheelchair).footprint
    course = place_goals(get_course(map_path), footprint, goals, count_field="--goals")
    course = dataclasses.replace(course, name="slam-building",
                                 description=f"A SLAM-like building ({width:g} x {height:g} m, seed {seed}) drawn "
                                             f"by lad world slam-building, {goals} goals placed by lad world goals")
    path = save_course(course, out / "course.yaml")
    h, w = course.grid.shape
    console.print(f"wrote {map_path}, {map_path.with_suffix('.pgm').name} and {path}: {w} x {h} pixels, "
                  f"{len(course.segments):,} segments, {goals} goals reachable for {get_spec(wheelchair).name} "
                  f"({time.perf_counter() - start:.1f} s)")


@app.command("check")
def check_cmd(
    name: str = typer.Argument(..., help="A built-in course name, a course YAML file or a bare map_server "
                                         "MAP.yaml."),
    wheelchair: str = typer.Option("arta", help="Wheelchair spec (name or YAML file) whose footprint must fit."),
    headings: int = typer.Option(32, help="Sampled headings of the configuration-space search (multiple of 4)."),
) -> None:
    """Check that a wheelchair can drive between all goals of a course (exits 2 naming the first bad goal).

    Example: lad world check test --wheelchair arta
    """
    from lad.sim.spec_yaml import get_spec
    from lad.world.catalogue import get_course
    from lad.world.reachability import check_goals_reachable

    course = get_course(name)
    spec = get_spec(wheelchair)
    if not course.goals:
        _console().print(f"{course.name}: a map without goals, nothing to check; place some with lad world goals "
                         f"{name} --count 8 --out course.yaml")
        return
    start = time.perf_counter()
    check_goals_reachable(course, spec.footprint, n_headings=headings)
    _console().print(f"{course.name}: {len(course.segments):,} segments, all {len(course.goals)} goals reachable "
                     f"for {spec.name} ({time.perf_counter() - start:.2f} s)")


@app.command("goals")
def goals_cmd(
    map_file: Path = typer.Argument(..., help="A map_server map (MAP.yaml, as SLAM writes it) or a course file."),
    count: int = typer.Option(..., "--count", "-n", min=2, max=200, help="Goals to place."),
    out: Path = typer.Option(..., "--out", "-o", help="The course YAML file to write (it references the map)."),
    clearance: float = typer.Option(None, min=0.0, help="[m] Least distance from a goal to any obstacle or unknown "
                                                        "cell (default: the footprint's radius + 0.15 m)."),
    wheelchair: str = typer.Option("arta", help="Wheelchair spec (name or YAML file) whose footprint must fit."),
    unknown_free: bool = typer.Option(False, "--unknown-free", help="Allow goals on grey (unknown-looking) cells "
                                                                    "that the map's free_thresh counts as free."),
    seed: int = typer.Option(0, min=0, help="Seed of track 2's order."),
    name: str = typer.Option(None, help="Course name (default: the output file's stem)."),
    picture: Path = typer.Option(None, "--png", help="Also draw the course to this PNG."),
) -> None:
    """Place N reachable, well-spread goals facing into free space on a map, plus two tracks through them.

    Every goal is a collision-free pose of the wheelchair's footprint, all in one connected component of its
    configuration space (each reachable from the others), spread by farthest-point sampling at least two
    footprint radii apart. Track 1 is a nearest-neighbour tour, track 2 a seeded random order. Refuses, in
    one line, when the wheelchair fits nowhere or fewer goals fit.

    Example: lad world goals maps/lab.yaml --count 8 --out lab.course.yaml --png lab.png
    """
    from lad.sim.spec_yaml import get_spec
    from lad.world.catalogue import get_course
    from lad.world.course import save_course
    from lad.world.goal_placement import place_goals

    base = get_course(map_file)
    spec = get_spec(wheelchair)
    start = time.perf_counter()
    course = place_goals(base, spec.footprint, count, clearance=clearance, unknown_free=unknown_free, seed=seed)
    course = dataclasses.replace(course, name=name or out.name.split(".")[0],
                                 description=f"{count} goals placed by lad world goals on {Path(map_file).name}")
    out.parent.mkdir(parents=True, exist_ok=True)
    save_course(course, out)
    console = _console()
    console.print(f"wrote {out}: {count} goals reachable for {spec.name}, tracks 1 ({len(course.tracks[1]) - 1} "
                  f"legs, {course.leg_lengths(1).sum():.0f} m) and 2 ({course.leg_lengths(2).sum():.0f} m) "
                  f"({time.perf_counter() - start:.1f} s)")
    if picture is not None:
        from lad.evaluate.plots import save_course_png

        console.print(f"wrote {save_course_png(course, picture)}")
