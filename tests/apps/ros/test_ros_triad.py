"""The triad on a real ROS 1 master: roscore, ``lad ros sim``, ``lad ros driver`` and ``lad ros assist`` with a
learned (ONNX) assistant, in one bounded run on loopback (:func:`lad.apps.ros.triad_run.run_ros_triad`).

Skipped, saying why, where Debian's ROS 1 packages are missing (``make ros`` installs them)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from lad.apps.ros.rosenv import ros_unavailable_reason
from lad.apps.ros.triad_run import write_sim_topic_map
from lad.sim.spec_yaml import get_spec

DOCS_TOPIC_MAP = Path(__file__).parents[3] / "docs" / "ros" / "lad-ros-topics.yaml"
STALE = 0.3  # [s] the assist node's failsafe
SCHEDULING = 0.06  # [s] tolerance for the processes' scheduling on a loaded machine (as lad serve's failsafe test)

reason = ros_unavailable_reason()
pytestmark = pytest.mark.skipif(reason is not None, reason=f"ROS 1 is not available here: {reason}")


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory):
    """A GLAD run trained for an epoch on a few short simulated laps: small, fast, and an ONNX network."""
    pytest.importorskip("torch")
    from lad.agents.help_policy import HelpPolicy
    from lad.data.dataset import build_dataset
    from lad.data.demonstration import demonstration_from_trace
    from lad.learn.glad_config import GladConfig
    from lad.learn.inputs import load_training_data
    from lad.learn.train import TrainConfig, train_glad
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.world.catalogue import get_course

    spec = get_spec("arta")
    demos = []
    for name, seconds, seed in (("train-corridor", 25.0, 1), ("validation", 15.0, 2), ("test", 10.0, 3)):
        course = get_course(name)
        goals = course.random_goal_sequence(np.random.default_rng(seed), 4)
        seat = Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="always"))
        trace = Triad(course, spec, [seat], TriadConfig(max_lap_time=seconds)).run_lap(goals, seed=seed)
        demos.append(demonstration_from_trace(trace, 0, spec))
    root = tmp_path_factory.mktemp("ros-model")
    dataset = build_dataset(demos, root / "dataset")
    small = GladConfig(conv_filters=(8, 16, 16), conv_kernels=(9, 5, 3), scan_hidden=24, driver_hidden=8,
                       dense=(32,), dropout=0.1)
    train_glad(load_training_data(dataset), root / "glad", model_config=small,
               train_config=TrainConfig(max_epochs=1, max_train_samples=300))
    return root / "glad"


@pytest.fixture(scope="module")
def run(tiny_model, tmp_path_factory):
    from lad.apps.ros.triad_run import run_ros_triad

    out = tmp_path_factory.mktemp("ros-run")
    # The tiny model is trained for one epoch: it runs every tick (its command is published and recorded) but
    # the driver does not ask it for help, so the short track is the disabled driver's to finish.
    report = run_ros_triad(out, assistant=f"model:{tiny_model}", help_policy="never")
    (out / "report.json").write_text(json.dumps(report.as_dict(), indent=1))
    print("\nlad ros triad:", json.dumps(report.summary()))
    return report


def test_the_chair_drives_a_short_track_with_the_learned_assistant_at_10_hz(run):
    assert run.track_done
    assert run.cmd_rate >= 9.5, run.summary()
    assert len(run.latencies) >= 20 and run.median_latency <= 0.020, run.summary()


def test_the_learned_assistant_ran_every_tick_without_failing(run):
    from lad.data.bag_reader import open_bag

    statuses = []
    with open_bag(run.bag) as reader:
        connections = [c for c in reader.connections if c.topic == "/lad/assist/status"]
        for connection, _, raw in reader.messages(connections=connections):
            statuses.append(json.loads(reader.deserialize(raw, connection.msgtype).data))
    ticks = [s for s in statuses if "compute_ms" in s and not s["failsafe"]]
    assert len(ticks) > 50
    assert all(s["model_failures"] == 0 for s in statuses)
    assert len({round(s["assistant"][1], 3) for s in ticks}) > 5  # a network's output, not a constant


def test_killing_the_driver_stops_the_chair(run):
    assert run.stop_command <= STALE + SCHEDULING, run.summary()
    # At rest once the base has braked from the speed it had, at the wheelchair's deceleration, plus a tick.
    braking = run.driver_kill_speed / get_spec("arta").max_linear_acceleration
    assert run.stop_rest <= STALE + SCHEDULING + braking + 0.1, run.summary()


def test_stopping_the_assistant_leaves_no_moving_command(run):
    assert run.assist_moving_before_stop > 0.2
    assert run.assist_last_command == [0.0, 0.0]


def test_the_recorded_bag_builds_into_a_dataset_through_the_documented_topic_map(run, tmp_path):
    from lad.apps.cli import main
    from lad.data.dataset import LadDataset

    code = main(["dataset", "build", run.bag, "--topic-map", str(DOCS_TOPIC_MAP), "--train", "test",
                 "--out", str(tmp_path / "dataset")])
    assert code == 0
    dataset = LadDataset(tmp_path / "dataset")
    assert dataset.info["total_frames"] > 100 and dataset.info["total_episodes"] == 1
    assert "privileged.intended" in dataset.info["features"]


def test_the_documented_topic_map_is_the_one_the_run_uses(tmp_path):
    written = yaml.safe_load(write_sim_topic_map(tmp_path / "map.yaml", "test", get_spec("arta")).read_text())
    assert yaml.safe_load(DOCS_TOPIC_MAP.read_text()) == written
