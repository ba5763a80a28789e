"""The whole triad on a real ROS master, end to end: what ``lad bench ros`` measures and the integration test
checks.

One run, every process on loopback and bounded in time:

1. ``roscore`` on a free port (never 11311: runs side by side do not meet), ``/use_sim_time`` set, then side by
   side ``lad ros sim`` (with ``--log``), ``rosbag record`` of the run, ``lad ros assist`` and ``lad ros driver``
   on a short track;
2. the chair drives the track (``track done`` from the driver): *rate* of cmd_vel and *latency* from each tick's
   scans leaving the simulator to the cmd_vel they cause arriving there (the simulator's monotonic clock);
3. the driver drives on; ``lad ros assist`` is stopped (SIGTERM) while the chair moves: the last command the
   base receives must be zero;
4. ``lad ros assist`` again; once the chair moves, ``lad ros driver`` is killed (SIGKILL, a crash): *stop time*
   from the kill to the first zero cmd_vel, and to the chair at rest;
5. everything is stopped (the bag closed by SIGINT) and killed if it lingers, even when a step failed.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import yaml

from lad.core.errors import LadError

BAG_TOPICS = ("/front_left/scan", "/front_right/scan", "/rear/scan", "/tf", "/tf_static", "/odom", "/map", "/joy",
              "/joy_assist", "/joy_intended", "/cmd_vel", "/cmd_vel_assist", "/goal", "/clock",
              "/lad/assist/status")


class RunFailed(LadError):
    """A step of the ROS run did not happen in time; the message names it and where the nodes' logs are."""


@dataclass
class RosRunReport:
    """What one run measured (times [s] on the simulator's monotonic clock).

    Attributes:
        track_done: the driver reported the track driven.
        track_time: [s] from the first command to ``track done``.
        cmd_rate: [Hz] cmd_vel messages per second while the track was driven.
        latencies: [s] per tick, scans out -> the cmd_vel they caused in (while driving).
        stop_command: [s] from killing the driver to the first zero cmd_vel.
        stop_rest: [s] from killing the driver to the chair at rest (|v| < 0.01 m/s, |ω| < 0.01 rad/s).
        assist_last_command: the last cmd_vel the base received after ``lad ros assist`` was stopped.
        assist_moving_before_stop: [m/s] the chair's speed when assist was stopped.
        driver_kill_speed: [m/s] the chair's speed when the driver was killed.
        bag: the ``rosbag record`` file.
        logs: the nodes' output files.
    """

    track_done: bool = False
    track_time: float = float("nan")
    cmd_rate: float = float("nan")
    latencies: list[float] = field(default_factory=list)
    stop_command: float = float("nan")
    stop_rest: float = float("nan")
    assist_last_command: list[float] | None = None
    assist_moving_before_stop: float = float("nan")
    driver_kill_speed: float = float("nan")
    bag: str | None = None
    logs: dict[str, str] = field(default_factory=dict)

    @property
    def median_latency(self) -> float:
        """[s]."""
        return float(np.median(self.latencies)) if self.latencies else float("nan")

    def summary(self) -> dict:
        """The figures, rounded, for tables and JSON."""
        lat = np.asarray(self.latencies) * 1e3
        return {"track_done": self.track_done, "track_time_s": round(self.track_time, 2),
                "cmd_rate_hz": round(self.cmd_rate, 3), "latency_ms_median": round(float(np.median(lat)), 2)
                if len(lat) else None, "latency_ms_p90": round(float(np.percentile(lat, 90)), 2) if len(lat) else None,
                "latency_ms_max": round(float(lat.max()), 2) if len(lat) else None, "latency_n": len(lat),
                "stop_command_ms": round(self.stop_command * 1e3, 1), "stop_rest_ms": round(self.stop_rest * 1e3, 1),
                "assist_last_command": self.assist_last_command,
                "assist_speed_at_stop": round(self.assist_moving_before_stop, 3),
                "driver_kill_speed": round(self.driver_kill_speed, 3)}

    def as_dict(self) -> dict:
        """Everything, for ``--json``."""
        return {**asdict(self), "summary": self.summary()}


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (the kernel's choice, never 11311)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def ros_environment(port: int, home: Path) -> dict[str, str]:
    """The environment of every process of a run: its own master on loopback, its own ROS_HOME for logs."""
    env = dict(os.environ)
    env.update(ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1", ROS_HOME=str(home),
               ROS_LOG_DIR=str(home / "log"), PYTHONUNBUFFERED="1")
    env.pop("ROS_HOSTNAME", None)
    return env


class _Processes:
    """The run's processes, their logs, and their end (SIGINT, then SIGKILL after a grace period)."""

    def __init__(self, out: Path, env: dict[str, str]):
        self.out, self.env = out, env
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}

    def start(self, name: str, argv: Sequence[str]) -> subprocess.Popen:
        log = self.out / f"{name}.log"
        self.logs[name] = log
        handle = open(log, "ab")  # noqa: SIM115 - the child holds it; closed with the process
        proc = subprocess.Popen(list(argv), stdout=handle, stderr=subprocess.STDOUT, env=self.env,
                                start_new_session=True)
        handle.close()
        self.procs[name] = proc
        return proc

    def text(self, name: str) -> str:
        return self.logs[name].read_text(encoding="utf-8", errors="replace") if name in self.logs else ""

    def wait_for(self, name: str, text: str, timeout: float, *, after: int = 0) -> None:
        """Until ``text`` appears in ``name``'s output (past byte ``after``); :class:`RunFailed` after ``timeout``
        [s] or when the process ends first."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.text(name)[after:]:
                return
            if self.procs[name].poll() is not None:
                raise RunFailed(f"{name} ended (status {self.procs[name].returncode}) before printing {text!r}; "
                                f"see {self.logs[name]}:\n{self.text(name)[-2000:]}")
            time.sleep(0.05)
        raise RunFailed(f"{name} did not print {text!r} within {timeout:.0f} s; see {self.logs[name]}:\n"
                        f"{self.text(name)[-2000:]}")

    def signal(self, name: str, sig: int) -> float:
        """Send ``sig`` to ``name``'s process group; returns when [s, monotonic]."""
        proc = self.procs[name]
        when = time.monotonic()
        if proc.poll() is None:
            os.killpg(proc.pid, sig)
        return when

    def stop(self, name: str, grace: float = 5.0) -> None:
        """SIGINT, then SIGKILL if it is still there after ``grace`` [s]."""
        proc = self.procs.get(name)
        if proc is None or proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, signal.SIGINT)
            proc.wait(grace)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5.0)
        except ProcessLookupError:
            pass

    def stop_all(self) -> None:
        for name in reversed(list(self.procs)):
            self.stop(name)


def _lad(*args: str) -> list[str]:
    return [sys.executable, "-m", "lad.apps.cli", *args]


def _events(log: Path) -> list[dict]:
    if not log.exists():
        return []
    events = []
    for line in log.read_text(encoding="utf-8").splitlines():
        try:
            events.append(json.loads(line))
        except json.JSONDecodeError:
            pass  # the line being written when it was read
    return events


def _wait_moving(log: Path, after: float, timeout: float, speed: float = 0.2) -> float:
    """Until the chair's odometry passes ``speed`` [m/s] after ``after`` [s, monotonic]; returns that speed."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for e in reversed(_events(log)):
            if e["event"] == "tick" and e["wall"] > after and abs(e["velocity"][0]) > speed:
                return abs(e["velocity"][0])
        time.sleep(0.1)
    raise RunFailed(f"the chair did not move faster than {speed} m/s within {timeout:.0f} s of {after:.1f}")


def write_sim_topic_map(path: Path, course: str, spec) -> Path:
    """The topic map of a recorded ``lad ros`` run (the one docs/ros.md shows), for ``lad dataset build``."""
    data = {"course": course, "stamps": "header", "scans": [{"topic": f"/{s.name}/scan"} for s in spec.scanners],
            "driver": {"topic": "/joy", "linear_axis": 1, "angular_axis": 0},
            "assistant": {"topic": "/joy_assist", "angular_axis": 0},
            "help": {"topic": "/joy", "button": 0}, "gaze": None, "intended": {"topic": "/joy_intended"}}
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def run_ros_triad(out: Path, *, assistant: str, course: str = "test", goals: Sequence[int] = (12, 10),
                  disability: str = "driver-3", help_policy: str = "never", wheelchair: str = "arta",
                  track_timeout: float = 90.0, start_timeout: float = 60.0) -> RosRunReport:
    """Run the triad on ROS in ``out`` (logs, the bag, the topic map) and measure it (see the module docstring).

    Raises:
        RunFailed: a step did not happen in time (the message quotes the node's output).
    """
    from lad.apps.ros.nodes import set_use_sim_time
    from lad.sim.spec_yaml import get_spec

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    port = free_port()
    env = ros_environment(port, out / "ros-home")
    procs = _Processes(out, env)
    spec = get_spec(wheelchair)
    topic_map = write_sim_topic_map(out / "topic-map.yaml", course, spec)
    sim_log = out / "sim-events.jsonl"
    report = RosRunReport(bag=str(out / "run.bag"))
    goal_text = " ".join(str(g) for g in goals)
    previous = None
    if threading.current_thread() is threading.main_thread():  # SIGTERM (timeout, a CI's cancel) ends it cleanly
        previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        procs.start("roscore", ["roscore", "-p", str(port)])
        procs.wait_for("roscore", "started core service", start_timeout)
        set_use_sim_time(True, env["ROS_MASTER_URI"])  # nodes read it once at their start: they start side by side
        procs.start("sim", _lad("ros", "sim", "--course", course, "--start", str(goals[0]), "--wheelchair", wheelchair,
                                "--log", str(sim_log)))
        procs.start("rosbag", ["rosbag", "record", "-O", str(out / "run.bag"), *BAG_TOPICS, "__name:=lad_record"])
        assist_args = _lad("ros", "assist", "--topic-map", str(topic_map), "--assistant", assistant,
                           "--wheelchair", wheelchair)
        procs.start("assist", assist_args)
        procs.start("driver", _lad("ros", "driver", "--course", course, "--goals", goal_text, "--disability",
                                   disability, "--help-policy", help_policy, "--wheelchair", wheelchair, "--endless"))
        procs.wait_for("sim", "ready", start_timeout)
        procs.wait_for("assist", "lad ros assist:", start_timeout)
        procs.wait_for("driver", "lad ros driver:", start_timeout)
        started = time.monotonic()
        procs.wait_for("driver", "track done", track_timeout)
        done = time.monotonic()
        report.track_done = True
        events = _events(sim_log)
        commands = [e for e in events if e["event"] == "cmd" and started <= e["wall"] <= done]
        if len(commands) >= 2:
            report.track_time = commands[-1]["wall"] - commands[0]["wall"]
            report.cmd_rate = (len(commands) - 1) / report.track_time
        report.latencies = [e["latency"] for e in commands if "latency" in e]
        # Stop the assistant while the chair moves: the base's last command must be zero.
        report.assist_moving_before_stop = _wait_moving(sim_log, done, 30.0)
        procs.signal("assist", signal.SIGTERM)
        procs.procs["assist"].wait(20.0)
        time.sleep(0.5)
        received = [e for e in _events(sim_log) if e["event"] == "cmd"]
        report.assist_last_command = received[-1]["cmd"] if received else None
        # The assistant again; once the chair moves, the driver crashes: the chair must stop.
        mark = len(procs.text("assist"))
        procs.start("assist", assist_args)
        procs.wait_for("assist", "lad ros assist:", start_timeout, after=mark)
        report.driver_kill_speed = _wait_moving(sim_log, time.monotonic(), 30.0)
        killed = procs.signal("driver", signal.SIGKILL)
        time.sleep(1.5)
        later = _events(sim_log)
        zero = [e["wall"] for e in later if e["event"] == "cmd" and e["wall"] > killed and not any(e["cmd"])]
        rest = [e["wall"] for e in later if e["event"] == "tick" and e["wall"] > killed
                and abs(e["velocity"][0]) < 0.01 and abs(e["velocity"][1]) < 0.01]
        report.stop_command = zero[0] - killed if zero else float("nan")
        report.stop_rest = rest[0] - killed if rest else float("nan")
    finally:
        procs.stop_all()
        report.logs = {name: str(path) for name, path in procs.logs.items()}
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return report


def _interrupt(signum, frame):  # noqa: ARG001 - signal's signature
    raise KeyboardInterrupt(f"signal {signum}")
