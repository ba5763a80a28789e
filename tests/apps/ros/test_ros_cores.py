"""The rospy-free cores of the ROS nodes: scans merged as bag import merges them, the assist node's failsafes
(stale inputs, a failing model, stopping), the simulated base's watchdog. No ROS needed."""

from __future__ import annotations

import numpy as np
import pytest

from lad.apps.ros.assist_core import AssistConfig, AssistCore
from lad.apps.ros.scans import LaserScanValues, ScanSet
from lad.apps.ros.sim_core import SimCore
from lad.apps.ros_cli import sim_topic_map
from lad.core.errors import InputError
from lad.data.scan_merge import merge_scans
from lad.data.topic_map import ScanTopic, TopicMap
from lad.sim.spec_yaml import get_spec
from lad.world.catalogue import get_course


@pytest.fixture(scope="module")
def arta():
    return get_spec("arta")


@pytest.fixture(scope="module")
def robot(arta):
    """A simulated chair on the test course and its first scans."""
    core = SimCore(get_course("test"), arta, start=12, seed=3)
    return core, core.initial()


def values(scanner, ranges, stamp=float("nan")) -> LaserScanValues:
    return LaserScanValues(scanner.name, scanner.angle_min, scanner.angle_increment, scanner.range_min,
                           scanner.range_max, ranges, stamp)


def mounts(spec):
    return [("base_link", s.name, s.x, s.y, s.yaw) for s in spec.scanners]


def feed(core_or_set, tick, now, add, stamp=float("nan")):
    out = None
    for scanner, ranges in tick.scans:
        out = add(f"/{scanner.name}/scan", values(scanner, ranges, stamp), now)
    return out


def test_live_scans_merge_exactly_as_bag_import_does(robot, arta):
    _, tick = robot
    scans = ScanSet(sim_topic_map(arta).scans)
    scans.add_transforms(mounts(arta))
    merged = feed(scans, tick, 0.0, scans.add)
    expected = merge_scans([r[None] for _, r in tick.scans], arta.scanners)[0]
    np.testing.assert_array_equal(merged, expected)
    assert np.isfinite(merged).sum() > 100


def test_a_scan_set_waits_for_every_scanner_and_for_its_mount(robot, arta):
    _, tick = robot
    scans = ScanSet(sim_topic_map(arta).scans)
    (first, r0), *rest = tick.scans
    for scanner, ranges in rest:
        assert scans.add(f"/{scanner.name}/scan", values(scanner, ranges), 0.0) is None
    assert scans.add(f"/{first.name}/scan", values(first, r0), 0.0) is None  # no transforms yet
    assert scans.missing_mounts == {s.name for s in arta.scanners}
    scans.add_transforms(mounts(arta))
    assert scans.merge() is not None


def test_a_scan_with_a_negative_increment_merges_like_its_reverse(arta):
    s = arta.scanners[2]
    ranges = np.linspace(0.5, 3.0, s.n_beams).astype(np.float32)
    forward, backward = (ScanSet([ScanTopic(topic="/rear/scan")], {"rear": (s.x, s.y, s.yaw)}) for _ in range(2))
    a = forward.add("/rear/scan", values(s, ranges), 0.0)
    last = s.angle_min + (s.n_beams - 1) * s.angle_increment
    b = backward.add("/rear/scan", LaserScanValues("rear", last, -s.angle_increment, s.range_min, s.range_max,
                                                   ranges[::-1].copy()), 0.0)
    np.testing.assert_array_equal(a, b)


class Raising:
    name = "broken"

    def reset(self, batch_size, rng):
        pass

    def act(self, observation):
        raise RuntimeError("onnxruntime: the model is gone")


class Nan(Raising):
    def act(self, observation):
        return np.array([np.nan])


class Left(Raising):
    def act(self, observation):
        return np.array([1.0])


def assist(arta, helper=None, **config) -> AssistCore:
    core = AssistCore(AssistConfig(**config), arta, sim_topic_map(arta), helper)
    core.on_transforms(mounts(arta))
    return core


def drive(core, robot, now, stick=(0.6, 0.0), help_on=False):
    _, tick = robot
    core.on_joy([stick[1], stick[0]], [int(help_on)], now)
    core.on_odom(tick.pose, tick.velocity, now)
    return feed(core, tick, now, core.on_scan)


def test_fresh_inputs_drive_the_chair_and_stale_ones_stop_it(arta, robot):
    core = assist(arta)
    out = drive(core, robot, 0.0)
    assert out.command[0] > 0.1 and out.status["failsafe"] == []
    assert core.check(0.29) is None  # still fresh
    stopped = core.check(0.31)  # the joystick (and everything else) is now older than 0.3 s
    assert stopped is not None and not np.any(stopped.command) and "joy" in stopped.status["failsafe"]
    # A tick from fresh scans but the old joystick: zero too.
    _, tick = robot
    core.on_odom(tick.pose, tick.velocity, 1.0)
    late = feed(core, tick, 1.0, core.on_scan)
    assert not np.any(late.command) and late.status["failsafe"] == ["joy"]


def test_a_failing_model_leaves_the_driver_in_control_and_says_so(arta, robot):
    left, driver_only = assist(arta, Left()), assist(arta)
    helped = drive(left, robot, 0.0, stick=(0.6, 0.0), help_on=True)
    assert helped.command[1] > 0.1 and helped.status["steering"] == "assistant"  # the model steers when asked
    plain = drive(driver_only, robot, 0.0, stick=(0.6, 0.0), help_on=True)
    for helper in (Raising(), Nan()):
        core = assist(arta, helper)
        out = drive(core, robot, 0.0, stick=(0.6, 0.0), help_on=True)
        np.testing.assert_allclose(out.command, plain.command)
        assert out.status["steering"] == "driver" and out.status["model_failures"] == 1
        assert out.status["model_error"] and not np.any(out.assistant)


def test_stopping_gives_a_zero_command(arta, robot):
    core = assist(arta)
    assert np.any(drive(core, robot, 0.0).command)
    assert not np.any(core.stop().command)


def test_the_simulated_assistant_needs_the_intended_topic(arta):
    from lad.agents.assistant import SimulatedAssistant

    with pytest.raises(Exception, match="intended"):
        AssistCore(AssistConfig(assistant="simulated"), arta, TopicMap(intended=None), SimulatedAssistant())


def test_assist_config_errors_name_the_file_and_key(tmp_path):
    path = tmp_path / "chair.yaml"
    path.write_text("rate: 10\nassitant: model:out/runs/glad\n")
    with pytest.raises(InputError, match=r"chair.yaml.*assitant"):
        AssistConfig.load(path)
    path.write_text("rate: -1\n")
    with pytest.raises(Exception, match="rate"):
        AssistConfig.load(path)
    path.write_text("topic_map: topics.yaml\nrate: 12\n")
    cfg = AssistConfig.load(path, {"rate": 8.0})
    assert cfg.rate == 8.0 and cfg.topic_map == str(tmp_path / "topics.yaml")


def test_the_simulated_base_forgets_an_old_command(arta):
    core = SimCore(get_course("test"), arta, start=12)
    core.on_cmd_vel(0.5, 0.0, now=0.0)
    assert core.step(0.1).command[0] == 0.5
    assert not np.any(core.step(0.6).command)  # older than cmd_timeout (0.5 s): the watchdog stops the base
    with pytest.raises(InputError):
        core.on_cmd_vel(float("nan"), 0.0, now=1.0)


def test_a_tick_handled_late_does_not_make_the_next_one_be_skipped(arta, robot):
    core = assist(arta)
    _, tick = robot

    def at(stamp, now):
        core.on_joy([0.0, 0.5], [0], now)
        core.on_odom(tick.pose, tick.velocity, now)
        return feed(core, tick, now, core.on_scan, stamp=stamp)

    assert at(0.0, 0.0) is not None
    assert at(0.1, 0.16) is not None  # handled 60 ms late
    assert at(0.2, 0.2) is not None  # 40 ms after the last by the clock, 100 ms by the stamps: a tick
    assert at(0.25, 0.25) is None  # a faster scanner's set 50 ms later: decimated to the model's 10 Hz
    assert at(0.3, 0.3) is not None


def test_without_ros_the_reason_says_how_to_install_it(monkeypatch):
    from lad.apps.ros import rosenv

    monkeypatch.setattr(rosenv.shutil, "which", lambda name: None)
    reason = rosenv.ros_unavailable_reason()
    assert reason is not None and "roscore" in reason and "apt-get install" in reason and "python3-rospy" in reason


def test_the_cores_are_free_of_rospy():
    """Only lad.apps.ros.nodes (and rosenv, which finds rospy) may import ROS: a ROS 2 wrapper reuses the rest."""
    import ast
    from pathlib import Path

    import lad.apps.ros as package

    ros_modules = {"rospy", "rosgraph", "genpy", "rosbag", "roslib", "sensor_msgs", "nav_msgs", "geometry_msgs",
                   "tf2_msgs", "std_msgs", "rosgraph_msgs"}
    for path in Path(package.__file__).parent.glob("*.py"):
        if path.name in ("nodes.py", "rosenv.py"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) else []
            assert not {n.split(".")[0] for n in names} & ros_modules, f"{path.name} imports {names}"


def test_assist_parameters_come_from_the_file_then_ros_params_then_options(tmp_path):
    from lad.apps.ros_cli import assist_config

    path = tmp_path / "chair.yaml"
    path.write_text("rate: 12\nstale_after: 0.25\nsafety: obstacle_avoidance\n")
    cfg = assist_config(path, {"rate": 5, "stale_after": 0.2}, {"rate": None, "stale_after": 0.3, "safety": None})
    assert (cfg.rate, cfg.stale_after, cfg.safety) == (5.0, 0.3, "obstacle_avoidance")


def test_a_calibration_file_is_a_disability_at_its_scale(tmp_path):
    from lad.agents.disabilities import catalogue_scale, get_disability
    from lad.apps.ros.driver_core import disability_from_file

    path = tmp_path / "driver-3.yaml"
    path.write_text(f"disability: driver-3\nscale: {catalogue_scale('driver-3')}\n")
    sticks = np.array([[0.5, 0.2], [0.8, -0.4]])

    def apply(d):
        rng = np.random.default_rng(7)
        return d.apply(sticks, d.initial_state(2, rng), time=1.0, rng=rng)[0]

    np.testing.assert_allclose(apply(disability_from_file(path)), apply(get_disability("driver-3")))
    path.write_text("disability: driver-3\nscale: 2.0\n")
    assert not np.allclose(apply(disability_from_file(path)), apply(get_disability("driver-3")))
    path.write_text("disability: driver-3\n")
    with pytest.raises(InputError, match="scale"):
        disability_from_file(path)
