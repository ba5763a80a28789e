"""``lad bag``: look into bags and repair interrupted recordings."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

app = typer.Typer(
    name="bag",
    help="ROS bags (ROS 1 .bag, ROS 2 sqlite3 or MCAP): inspect and repair.\n\nExample: lad bag info out/bags/lap-1",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.command("info")
def info(bag: Path = typer.Argument(..., help="A ROS 1 .bag file, a ROS 2 bag directory, or a .mcap/.db3 file.")
         ) -> None:
    """Topics, message types and counts, duration and what was run.

    Example: lad bag info out/record/test/track-1/driver-3-simulated/lap-1
    """
    from lad.data.bag_reader import bag_info

    found = bag_info(bag)
    console = Console(width=160)
    table = Table(title=f"{bag} ({found.storage}): {found.message_count} messages over {found.duration:.1f} s",
                  title_justify="left")
    for column in ("topic", "type", "messages", "rate [Hz]"):
        table.add_column(escape(column), justify="right" if column in ("messages", "rate [Hz]") else "left")
    for name, topic in found.topics.items():
        rate = f"{topic.count / found.duration:.1f}" if found.duration > 0 and topic.count > 1 else ""
        table.add_row(name, topic.msgtype, str(topic.count), rate)
    console.print(table)
    for key, value in sorted(found.custom.items()):
        console.print(f"{key}: {value}")


@app.command("repair")
def repair(bag: Path = typer.Argument(..., help="The bag directory (every .mcap file in it) or a bare .mcap file."),
           out: Path = typer.Option(None, help="Write the repaired bag here (a new directory) instead of replacing "
                                    "the old one."),
           ) -> None:
    """Recover an interrupted recording (truncated MCAP file, no metadata.yaml) or index a split bag whose
    metadata.yaml was lost: every whole chunk of every MCAP file becomes one complete bag.

    The old files are replaced only after the new bag has been written and read back; a complete bag is
    refused (nothing to repair).

    Example: lad bag repair out/record/test/track-1/driver-3-simulated/lap-1
    """
    from lad.data.bag_repair import repair_bag

    report = repair_bag(bag, out=out)
    dropped = f", {report.dropped_bytes} bytes at the end dropped" if report.dropped_bytes else ""
    print(f"repaired {report.path}: {report.messages} messages kept from {report.files} MCAP file(s){dropped}; "
          "topics: " + ", ".join(f"{t} {n}" for t, n in report.topics.items()))
