"""``lad dataset``: build LAD datasets from bags, and look at them."""

from __future__ import annotations

import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

app = typer.Typer(
    name="dataset",
    help="LAD datasets (LeRobotDataset v3 layout) built from bags.\n\n"
         "Example: lad dataset build out/record --out out/dataset",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _split(text: str | None) -> tuple[str, ...]:
    return tuple(s for s in (text or "").split(",") if s)


def find_bags(paths: list[Path]) -> list[Path]:
    """Bags named or found under directories: ROS 1 ``.bag`` files and ROS 2 bag directories."""
    from lad.core.errors import BagError

    found: list[Path] = []
    for path in paths:
        if path.is_dir() and not (path / "metadata.yaml").exists() and not any(path.glob("*.mcap")):
            indexed = {p.parent for p in path.rglob("metadata.yaml")}
            found += sorted(indexed | set(path.rglob("*.bag")))
            unindexed = sorted({p.parent for p in path.rglob("*.mcap")} - indexed)
            if unindexed:
                print(f"note: skipped {len(unindexed)} folder(s) with MCAP files but no metadata.yaml (interrupted "
                      f"recordings or split bags), e.g. {unindexed[0]}; `lad bag repair FOLDER` recovers one",
                      file=sys.stderr)
        elif path.exists():
            found.append(path)
        else:
            raise BagError(path, "no such bag or directory", "give bag directories, .bag files or their folders")
    if not found:
        raise BagError(", ".join(map(str, paths)), "contains no bags", "record some with `lad record`")
    return found


@app.command("build")
def build(
    *,
    bags: list[Path] = typer.Argument(..., help="Bags, or directories searched for bags (e.g. a `lad record` run)."),
    out: Path = typer.Option(..., help="The dataset directory to write."),
    topic_map: Path = typer.Option(None, help="YAML topic map for bags with other topic names or types."),
    course: str = typer.Option(None, help="The course of every bag (else the bag's lad.course or the map's)."),
    train: str = typer.Option(None, help="Comma-separated training courses (default: the catalogue's roles)."),
    validation: str = typer.Option(None, help="Comma-separated validation course(s)."),
    test: str = typer.Option(None, help="Comma-separated test course(s)."),
    channels: int = typer.Option(72, help="K: scan groups after the valid average (a divisor of 720)."),
    window: int = typer.Option(20, help="T: frames per sample (20 = 2 s at 10 Hz)."),
    near_range: float = typer.Option(0.3, help="Distance in metres that reads 1 after inversion."),
    help_weight: float = typer.Option(10.0, help="Sample weight of frames with help asked for."),
    no_help_weight: float = typer.Option(1.0, help="Sample weight of the other frames."),
    gaze: str = typer.Option("auto", help="auto | yes | no: include the driver's gaze."),
    overwrite: bool = typer.Option(False, help="Replace an existing dataset at --out."),
) -> None:
    """Synchronise bags to 10 Hz, preprocess, split by course and write the dataset atomically.

    Built-in courses take their catalogue's split; other courses train unless --train/--validation/--test name
    them. Bags recorded without an assistant (topic map `assistant: null`) make a driver-only dataset: the driver
    columns without the assistant's target, not for lad train.

    Example: lad dataset build out/record --out out/dataset --validation validation --test test

    A lab's teleop bags: lad dataset build lab-bags/ --topic-map lab.yaml --course lab-corridor --out out/lab
    """
    from lad.data.bag_reader import read_demonstration
    from lad.data.dataset import DatasetConfig, LadDataset, SplitRule, build_dataset
    from lad.data.preprocess import PreprocessConfig
    from lad.data.topic_map import load_topic_map

    paths = find_bags(bags)
    tm = load_topic_map(topic_map) if topic_map else None
    config = DatasetConfig(preprocess=PreprocessConfig(n_channels=channels, window=window, near_range=near_range),
                           help_weight=help_weight, no_help_weight=no_help_weight, gaze=gaze)
    rule = SplitRule(train=_split(train) or None, validation=_split(validation), test=_split(test))
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, transient=True) as bar:
        task = bar.add_task("reading bags", total=len(paths))
        sources = [lambda p=p: read_demonstration(p, tm, course=course) for p in paths]
        build_dataset(sources, out, config=config, splits=rule, overwrite=overwrite,
                      progress=lambda done: bar.update(task, completed=done))
    ds = LadDataset(out)
    _print_info(ds)
    unnamed = rule.unnamed_courses(e["course"] for e in ds.episodes)
    if unnamed:
        print(f"note: {', '.join(unnamed)} {'is not a built-in course' if len(unnamed) == 1 else 'are not built-in'}"
              " and no split was named, so every episode is in the training split; hold courses out with "
              "--validation COURSE --test COURSE (lad train needs a validation split)")


def _print_info(ds) -> None:
    console = Console(width=160)
    info = ds.info
    table = Table(title=f"{ds.root}: {info['total_episodes']} episodes, {info['total_frames']} frames at "
                  f"{info['fps']:g} Hz, window {ds.window}", title_justify="left")
    for column in ("split", "courses", "episodes", "frames", "help fraction"):
        table.add_column(escape(column), justify="left" if column in ("split", "courses") else "right")
    for split in ("train", "validation", "test"):
        eps = [ds.episodes[i] for i in ds.episode_indices(split)]
        frames = sum(e["length"] for e in eps)
        helped = sum(e["help_fraction"] * e["length"] for e in eps)
        table.add_row(split, ", ".join(sorted({e["course"] for e in eps})), str(len(eps)), str(frames),
                      f"{helped / frames:.3f}" if frames else "")
    console.print(table)
    shapes = Table(title="features (per frame; samples are windows of these)", title_justify="left")
    for column in ("feature", "dtype", "shape", "names"):
        shapes.add_column(escape(column))
    for name, feature in info["features"].items():
        names = feature["names"]
        shown = "" if names is None else ", ".join(names[:4]) + (" ..." if len(names) > 4 else "")
        shapes.add_row(name, feature["dtype"], str(tuple(feature["shape"])), shown)
    console.print(shapes)
    if not ds.has_action:
        from lad.data.dataset import DRIVER_ONLY_NOTE

        console.print(f"note: {DRIVER_ONLY_NOTE}")


@app.command("info")
def info(directory: Path = typer.Argument(..., help="A dataset directory.")) -> None:
    """Shapes, episodes and frames per split, help fraction.

    Example: lad dataset info out/dataset
    """
    from lad.data.dataset import LadDataset

    _print_info(LadDataset(directory))


app.command("inspect", help="Same as `lad dataset info`.\n\nExample: lad dataset inspect out/dataset")(info)


@app.command("show")
def show(directory: Path = typer.Argument(..., help="A dataset directory."),
         episode: int = typer.Option(0, help="The episode's index (lad dataset info lists them by split)."),
         out: Path = typer.Option(Path("signals.png"), help="The PNG to write.")) -> None:
    """Plot one episode: driver input, target, help flag and the scan as an image over time.

    Example: lad dataset show out/dataset --episode 0 --out signals.png
    """
    from lad.core.errors import DatasetError
    from lad.data.dataset import LadDataset
    from lad.evaluate.dataset_plots import save_signals_png

    ds = LadDataset(directory)
    if not 0 <= episode < len(ds.episodes):
        raise DatasetError(directory, f"has no episode {episode}", f"an index in 0..{len(ds.episodes) - 1}")
    e = ds.episodes[episode]
    frames = ds.frames(None)
    rows = slice(e["dataset_from_index"], e["dataset_to_index"])
    path = save_signals_png({k: v[rows] for k, v in frames.items()}, out,
                            title=f"episode {episode}: {e['course']} ({e['split']}), {e['driver']}")
    print(f"wrote {path}")
