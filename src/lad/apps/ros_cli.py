"""``lad ros``: lad as live ROS 1 nodes — the assistant on the chair, and the simulator and a simulated driver
so the whole triad runs on ROS (issue 20). See docs/ros.md."""

from __future__ import annotations

from pathlib import Path

import typer

# roslaunch and `rosrun`-style calls append ROS arguments (`__name:=lad_assist`, `_rate:=10`, `scan:=/front`);
# rospy reads them from sys.argv itself, so the node commands let them through and refuse anything else.
ROS_ARGS = {"allow_extra_args": True, "ignore_unknown_options": True}

app = typer.Typer(help="lad as live ROS 1 nodes: assist (on the chair), sim (the robot), driver (a simulated "
                  "driver).\n\nExample: lad ros assist --config chair.yaml", no_args_is_help=True)


def _check_ros_args(ctx: typer.Context) -> None:
    from lad.core.errors import InputError

    for arg in ctx.args:
        if ":=" not in arg:
            raise InputError(ctx.command_path, "argument", arg, "an option of --help, or a ROS argument NAME:=VALUE "
                             "(a remapping, _param:=value, __name:=node)")


@app.command(context_settings=ROS_ARGS)
def assist(
    ctx: typer.Context,
    config: Path = typer.Option(None, help="A YAML file of the node's parameters (docs/ros.md); ROS private params "
                                "(~assistant, ~rate, ...) override it, and the options below override both."),
    topic_map: Path = typer.Option(None, help="The topic map YAML (as for `lad dataset build`): scans, mounts, "
                                   "the driver's Joy axes and help button."),
    assistant: str = typer.Option(None, help="model:RUN (a GLAD run of lad train) | simulated | none."),
    wheelchair: str = typer.Option(None, help="A wheelchair preset (lad wheelchair list) or a spec YAML file."),
    rate: float = typer.Option(None, help="[Hz] the most commands per second (default 10, the model's frames)."),
    safety: str = typer.Option(None, help="collision_avoidance | obstacle_avoidance | off."),
    arbitration: str = typer.Option(None, help="ask_for_help | takeover | blend."),
    name: str = typer.Option("lad_assist", help="The ROS node's name."),
) -> None:
    """The node on the chair: the chair's LaserScans (merged as bag import merges them), the driver's Joy and
    Odometry in; cmd_vel out, from ask-for-help arbitration of the driver and the assistant through the
    safety layer. Stale inputs (> 0.3 s) stop the chair; a failing model leaves the driver in control.

    Example: lad ros assist --topic-map chair-topics.yaml --assistant model:out/runs/glad --wheelchair arta

    Example (parameters in a file): lad ros assist --config chair.yaml
    """
    from lad.apps.ros.nodes import ros_param_overrides, run_assist

    _check_ros_args(ctx)
    options = {"topic_map": None if topic_map is None else str(topic_map), "assistant": assistant,
               "wheelchair": wheelchair, "rate": rate, "safety": safety, "arbitration": arbitration}

    def make_core():
        from lad.apps.ros.assist_core import CONFIG_KEYS

        return build_assist_core(assist_config(config, ros_param_overrides(sorted(CONFIG_KEYS)), options))

    run_assist(make_core, name=name)


def assist_config(path, ros_params: dict, options: dict):
    """The assist node's parameters: the YAML file, then the ROS params, then the options given (``None``: not
    given, so the ROS param or the file's value stays)."""
    from lad.apps.ros.assist_core import AssistConfig

    given = {k: v for k, v in options.items() if v is not None}
    return AssistConfig.load(path, {**ros_params, **given})


def build_assist_core(cfg):
    """The :class:`~lad.apps.ros.assist_core.AssistCore` of a config: its wheelchair, topic map, assistant."""
    from lad.agents.assistant import SimulatedAssistant
    from lad.apps.ros.assist_core import SIMULATED, AssistCore
    from lad.data.topic_map import TopicMap, load_topic_map
    from lad.sim.spec_yaml import get_spec

    spec = get_spec(cfg.wheelchair)
    topic_map = TopicMap() if cfg.topic_map is None else load_topic_map(cfg.topic_map)
    helper = None
    if cfg.assistant == SIMULATED:
        helper = SimulatedAssistant()
    elif cfg.assistant.startswith("model:"):
        from lad.apps.drive_cli import resolve_assistant

        helper, _ = resolve_assistant(cfg.assistant, None, spec)
    return AssistCore(cfg, spec, topic_map, helper)


@app.command(context_settings=ROS_ARGS)
def sim(
    ctx: typer.Context,
    course: str = typer.Option("test", help="A built-in course (lad world list) or a course YAML file."),
    start: int = typer.Option(None, help="The goal id to start at (default: the first goal of --track)."),
    track: int = typer.Option(1, help="The course's track whose first goal is the start."),
    wheelchair: str = typer.Option("arta", help="A wheelchair preset (lad wheelchair list) or a spec YAML file."),
    seed: int = typer.Option(0, help="Seed of the scanners' noise."),
    cmd_timeout: float = typer.Option(0.5, help="[s] a cmd_vel older than this counts as zero (the base's "
                                      "watchdog)."),
    use_sim_time: bool = typer.Option(True, help="Publish /clock and set /use_sim_time (start this node first)."),
    log: Path = typer.Option(None, help="Write every tick and command received as JSON lines (for benchmarks)."),
    max_time: float = typer.Option(None, help="[s] stop after this much simulated time."),
) -> None:
    """The simulator as a ROS robot at 10 ticks/s of wall-clock time: each scanner's LaserScan
    (/<scanner>/scan), /odom, /tf, latched /map and /tf_static, /clock; drives with /cmd_vel.

    Example: lad ros sim --course test --track 1
    """
    from lad.apps.ros.nodes import run_sim
    from lad.apps.ros.sim_core import SimCore
    from lad.core.errors import InputError
    from lad.sim.spec_yaml import get_spec

    _check_ros_args(ctx)
    from lad.world.catalogue import get_course

    the_course = get_course(course)
    if start is None:
        if track not in the_course.tracks:
            raise InputError(the_course.name, "track", track, f"one of the course's tracks {sorted(the_course.tracks)}")
        start = the_course.tracks[track][0]
    core = SimCore(the_course, get_spec(wheelchair), start=start, seed=seed, cmd_timeout=cmd_timeout)
    run_sim(core, use_sim_time=use_sim_time, log=log, max_time=max_time)


@app.command(context_settings=ROS_ARGS)
def driver(
    ctx: typer.Context,
    course: str = typer.Option("test", help="A built-in course (lad world list) or a course YAML file."),
    track: int = typer.Option(1, help="The course's track to drive."),
    goals: str = typer.Option(None, help="Goal ids to drive instead of a track, e.g. '12 1' (the first is the "
                              "start: give `lad ros sim --start` the same)."),
    disability: str = typer.Option("driver-3", help="'optimal', a catalogue disability (lad disability list) or a "
                                   "`lad disability calibrate` YAML file (a disability at another scale)."),
    help_policy: str = typer.Option("always", help="When the driver presses the help button: always | never | "
                                    "threshold."),
    wheelchair: str = typer.Option("arta", help="A wheelchair preset (lad wheelchair list) or a spec YAML file."),
    topic_map: Path = typer.Option(None, help="The topic map whose scans the driver sees (default: "
                                   "each scanner of the wheelchair on /<scanner>/scan)."),
    endless: bool = typer.Option(False, help="After the track, drive on to random goals."),
    seed: int = typer.Option(0, help="Seed of the disability and the endless goals."),
) -> None:
    """A simulated disabled driver at the chair's joystick: the optimal driver's intent through a catalogue
    disability, published as the driver's Joy (axes: angular, linear; buttons: help) and /joy_intended.

    Example: lad ros driver --course test --track 1 --disability driver-3 --help-policy always
    """
    from lad.agents.help_policy import HelpPolicy
    from lad.apps.ros.driver_core import DriverCore
    from lad.apps.ros.nodes import run_driver
    from lad.core.errors import InputError
    from lad.data.topic_map import load_topic_map
    from lad.sim.spec_yaml import get_spec

    _check_ros_args(ctx)
    from lad.world.catalogue import get_course

    the_course, spec = get_course(course), get_spec(wheelchair)
    if goals is not None:
        try:
            chosen = [int(g) for g in goals.replace(",", " ").split()]
        except ValueError:
            raise InputError("lad ros driver", "goals", goals, "goal ids separated by spaces, e.g. '12 1'") from None
    elif track in the_course.tracks:
        chosen = list(the_course.tracks[track])
    else:
        raise InputError(the_course.name, "track", track, f"one of the course's tracks {sorted(the_course.tracks)}")
    tm = load_topic_map(topic_map) if topic_map is not None else sim_topic_map(spec)
    if disability.endswith((".yaml", ".yml")) or Path(disability).is_file():
        from lad.apps.ros.driver_core import disability_from_file

        disability = disability_from_file(disability)
    core = DriverCore(the_course, spec, chosen, disability=disability, help_policy=HelpPolicy(kind=help_policy),
                      seed=seed, endless=endless)
    run_driver(core, tm)


def sim_topic_map(spec):
    """The topic map of ``lad ros sim``'s topics for a wheelchair: each scanner on ``/<scanner>/scan``, lad's
    own Joy topics."""
    from lad.data.topic_map import ScanTopic, TopicMap

    return TopicMap(scans=tuple(ScanTopic(topic=f"/{s.name}/scan") for s in spec.scanners))


@app.command()
def bench(
    assistant: str = typer.Option("simulated", help="model:RUN (a GLAD run of lad train) | simulated | none."),
    out: Path = typer.Option(Path("out/bench/ros"), help="Directory for the nodes' logs, the bag and report.json."),
    course: str = typer.Option("test", help="The course."),
    goals: str = typer.Option("12 10", help="The short track: goal ids, the first is the start."),
    disability: str = typer.Option("driver-3", help="The simulated driver's disability."),
    help_policy: str = typer.Option("never", help="When the simulated driver asks for help."),
) -> None:
    """The triad on a real roscore (started here on a free loopback port): cmd_vel rate, scan-to-cmd_vel
    latency, the stop after the driver is killed, the command left when the assistant is stopped.

    Example: lad ros bench --assistant model:out/runs/glad --out out/bench/ros
    """
    import json

    from rich.console import Console
    from rich.table import Table

    from lad.apps.ros.rosenv import RosUnavailableError, ros_unavailable_reason
    from lad.apps.ros.triad_run import run_ros_triad
    from lad.core.errors import InputError

    reason = ros_unavailable_reason()
    if reason is not None:
        raise RosUnavailableError(reason)
    try:
        chosen = [int(g) for g in goals.replace(",", " ").split()]
    except ValueError:
        raise InputError("lad ros bench", "goals", goals, "goal ids separated by spaces, e.g. '12 10'") from None
    report = run_ros_triad(out, assistant=assistant, course=course, goals=chosen, disability=disability,
                           help_policy=help_policy)
    (Path(out) / "report.json").write_text(json.dumps(report.as_dict(), indent=1), encoding="utf-8")
    summary = report.summary()
    table = Table(title=f"lad ros: {course} goals {goals}, {disability}, assistant {assistant}", title_justify="left")
    table.add_column("figure")
    table.add_column("value", justify="right")
    for key, value in summary.items():
        table.add_row(key, str(value))
    Console().print(table)
    print(f"report: {Path(out) / 'report.json'}")
