"""``lad drive``: laps of the triadic interaction on a course, with metrics, the trace and a picture."""

from __future__ import annotations

import contextlib
import time
from pathlib import Path

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table


def resolve_assistant(name: str, course, spec):
    """What ``--assistant NAME`` means for a :class:`lad.triad.loop.Seat`: ``(assistant, make_remote)``.

    ``none``, ``simulated`` and ``remote`` stay names (``make_remote`` builds remote assistants for ``course``
    and ``spec``); ``model:RUN`` loads the learned assistant of a ``lad train`` run (one object serves every
    seat that names it).
    """
    if name.startswith("model:"):
        from lad.learn.assistant import LearnedAssistant

        return LearnedAssistant.from_run(name[len("model:"):]), None
    if name == "remote":
        from lad.agents.remote_assistant import remote_assistant_factory

        return name, remote_assistant_factory(course, spec)
    return name, None


def drive(
    *,
    course: str = typer.Option("test", help="A built-in course (lad world list) or a course YAML file."),
    track: int = typer.Option(1, help="The course's track number."),
    driver: str = typer.Option("driver-3", help="'optimal', a disability (lad disability list) or a disability file "
                                                 "(NAME.yaml, lad disability check)."),
    assistant: str = typer.Option("none", help="none | simulated | remote | model:RUN (a GLAD run of lad train)."),
    help_policy: str = typer.Option("always", help="When the driver asks for help: always | never | threshold."),
    arbitration: str = typer.Option("ask_for_help", help="ask_for_help | takeover | blend"),
    safety: str = typer.Option("collision_avoidance", help="collision_avoidance | obstacle_avoidance | off"),
    wheelchair: str = typer.Option("arta", help="A wheelchair preset (lad wheelchair list) or a spec YAML file."),
    laps: int = typer.Option(5, min=1, help="Laps, driven side by side in one batched run."),
    seed: int = typer.Option(0, help="Seed of the run: the same seed gives the same laps."),
    max_lap_time: float = typer.Option(600.0, help="Seconds after which a lap not finished counts as not finished."),
    out: Path = typer.Option(Path("out/drive"), help="Directory for the trace and the lap pictures."),
    record: Path = typer.Option(None, help="Also record the laps as a ROS 2 bag (MCAP): BAG for one lap, "
                                "BAG/lap-N for several."),
    live: int = typer.Option(None, help="Stream lap 1's topics to Foxglove / Lichtblick on this port (Foxglove "
                             "WebSocket, ws://HOST:PORT) and drive in real time, 10 ticks/s."),
    live_host: str = typer.Option("127.0.0.1", help="The live view's address (127.0.0.1: this machine only)."),
) -> None:
    """Drive laps of a track and report lap time, path distance, escape time and interventions.

    Example: lad drive --course test --track 1 --driver driver-3 --assistant simulated --help-policy always --laps 5

    Recording: lad drive --course test --laps 1 --record out/bags/test-lap

    Learned assistant: lad drive --course test --driver driver-3 --assistant model:out/runs/glad --help-policy always

    Live view in Foxglove (open ws://127.0.0.1:8765): lad drive --course test --laps 1 --live 8765
    """
    from lad.agents.help_policy import HelpPolicy
    from lad.control.arbitration import ArbitrationConfig
    from lad.control.safety import SafetyConfig
    from lad.core.errors import InputError
    from lad.evaluate.lap_plots import save_lap_png
    from lad.evaluate.metrics import METRICS, UNITS, lap_metrics, summarise
    from lad.sim.spec_yaml import get_spec
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.world.catalogue import get_course

    the_course = get_course(course)
    if track not in the_course.tracks:
        raise InputError(the_course.name, "track", track, f"one of the course's tracks {sorted(the_course.tracks)}")
    config = TriadConfig(arbitration=ArbitrationConfig(mode=arbitration), safety=SafetyConfig(mode=safety),
                         max_lap_time=max_lap_time)
    spec = get_spec(wheelchair)
    helper, make_remote = resolve_assistant(assistant, the_course, spec)
    seat = Seat(driver=driver, assistant=helper, help_policy=HelpPolicy(kind=help_policy))
    triad = Triad(the_course, spec, [seat] * laps, config, make_remote=make_remote)
    goals = the_course.tracks[track]
    console = Console()
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    bags = None
    if record is not None:  # the bags stream while the laps are driven (a crash leaves readable bags)
        from lad.data.bag_sink import StreamedLaps

        bags = StreamedLaps(record, laps, spec=spec, course=the_course,
                            metadata={"lad.seed": str(seed), "lad.help_policy": help_policy, "lad.driver": driver,
                                      "lad.assistant": seat.assistant_name,
                                      "lad.track": " ".join(str(g) for g in goals)})
    sinks = [] if bags is None else [bags.sink]
    view = None
    if live is not None:
        from lad.apps.live import LiveView

        view = LiveView(the_course, spec, port=live, host=live_host, dt=config.sim.dt)
        sinks.append(view)
        console.print(f"live view: open ws://{live_host}:{view.port} in Foxglove or Lichtblick (Foxglove WebSocket)")

    def sink(tick) -> None:
        for each in sinks:
            each(tick)

    with Progress(*columns, console=console, transient=True) as bar, bags or contextlib.nullcontext():
        task = bar.add_task(f"{laps} lap(s) of track {track}: goals reached", total=laps * (len(goals) - 1))
        lap = triad.start_lap(goals, seed=seed, progress=lambda done, total: bar.update(task, completed=done),
                                  sink=sink if sinks else None)
        start = time.monotonic()
        try:
            while not lap.done:
                lap.step()
                if view is not None:  # real time: tick k is shown at start + k * dt
                    time.sleep(max(0.0, start + lap.n_ticks * config.sim.dt - time.monotonic()))
        finally:
            if view is not None:
                view.close()
        trace = lap.trace()
        if bags is not None:
            bags.finish(trace)
    out.mkdir(parents=True, exist_ok=True)
    trace_path = trace.save(out / "trace.npz")
    metrics = lap_metrics(trace)
    table = Table(title=f"{the_course.name}, track {track}: {driver}, assistant {seat.assistant_name}, "
                  f"help {help_policy} — mean (std) over {laps} lap(s)", title_justify="left")
    for name in METRICS:
        table.add_column(escape(f"{name} [{UNITS[name]}]" if UNITS[name] else name), justify="right")
    table.add_column("finished", justify="right")
    finished = int(np.isfinite(trace.finish_time).sum())
    table.add_row(*(str(summarise(metrics[name])) for name in METRICS), f"{finished}/{laps}")
    console.print(table)
    pictures = [save_lap_png(the_course, trace, out / f"lap-{b + 1}.png", b) for b in range(min(laps, 5))]
    console.print(f"trace: {trace_path}\nlaps:  {', '.join(str(p) for p in pictures)}")
    if bags is not None:
        console.print(f"bags:  {', '.join(str(p) for p in bags.paths)}")

