"""Deployment: the ONNX export computes what the torch network does, the learned assistant in the loop sees
exactly the dataset builder's features, and it helps the disabled driver on a course it never saw."""

from __future__ import annotations

import numpy as np
import pytest

from lad.agents.help_policy import HelpPolicy
from lad.apps.cli import main
from lad.data.bag_reader import read_demonstration
from lad.data.bag_writer import record_trace
from lad.data.dataset import LadDataset, SplitRule, build_dataset
from lad.evaluate.metrics import lap_metrics
from lad.learn.assistant import LearnedAssistant
from lad.learn.export import OUTPUT, onnx_model, onnx_parity
from lad.learn.inputs import load_training_data
from lad.learn.train import TrainConfig, train_glad
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.world.catalogue import get_course

from .test_glad import SMALL


@pytest.fixture(scope="module")
def run(small_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("deploy") / "glad"
    train_glad(load_training_data(small_dataset), out, model_config=SMALL,
               train_config=TrainConfig(max_epochs=2, max_train_samples=1000))
    return out


def test_onnxruntime_computes_what_torch_computes(small_dataset):
    pytest.importorskip("torch", reason="the torch backend is an optional extra: pip install -e '.[torch]'")
    data = load_training_data(small_dataset)
    result = train_glad(data, None, model_config=SMALL, train_config=TrainConfig(max_epochs=1, max_train_samples=300,
                                                                                  backend="torch"))
    from lad.learn.export import export_onnx

    path = export_onnx(result.model, small_dataset.parent / "parity", window=data.window)
    batch = data.split("validation").batch(np.arange(0, 600, 3))
    assert onnx_parity(result.model, path, batch["scan"], batch["driver"]) < 1e-5
    rng = np.random.default_rng(0)  # and off the data, batch size 1 included
    for n in (1, 7):
        scan, driver = rng.random((n, 20, 72), dtype=np.float32), rng.uniform(-1, 1, (n, 20, 2)).astype(np.float32)
        assert onnx_parity(result.model, path, scan, driver) < 1e-5


def test_the_assistant_in_the_loop_sees_the_dataset_builders_features_of_its_recorded_lap(run, tmp_path):
    spec, course = get_spec("arta"), get_course("test")
    assistant = LearnedAssistant.from_run(run)
    seats = [Seat(driver="driver-3", assistant=assistant, help_policy=HelpPolicy(kind="always"))] * 2
    trace = Triad(course, spec, seats, TriadConfig(max_lap_time=8.0)).run_lap(course.tracks[1], seed=1)
    bags = record_trace(trace, tmp_path / "bags", spec=spec, course=course)
    root = build_dataset([lambda p=p: read_demonstration(p) for p in bags], tmp_path / "ds",
                         splits=SplitRule(train=("test",)))
    samples = LadDataset(root).samples("train")
    offline = onnx_model(run / "model.onnx").run([OUTPUT], {"scan": samples["observation.scan"],
                                                              "driver": samples["observation.driver"]})[0]
    online = np.concatenate([trace.assistant[trace.lap_ticks(b), b, 0] for b in range(2)])
    assert len(online) == len(offline) == 160
    np.testing.assert_allclose(online, np.clip(offline, -1, 1), atol=1e-6)


def test_lad_drive_takes_a_model_run_as_the_assistant(run, tmp_path, capsys):
    status = main(["drive", "--course", "test", "--laps", "1", "--max-lap-time", "5", "--assistant", f"model:{run}",
                   "--out", str(tmp_path / "drive")])
    assert status == 0, capsys.readouterr().err
    assert f"assistant model:{run.name}" in capsys.readouterr().out.replace("\n", "")
    assert main(["drive", "--course", "test", "--laps", "1", "--assistant", f"model:{tmp_path}/none",
                 "--out", str(tmp_path / "drive")]) == 2


@pytest.mark.slow
def test_the_learned_assistant_improves_lap_time_over_the_unassisted_driver_on_an_unseen_course(tmp_path):
    """GLAD trained on 2 laps of 150 s on each training course (validation: 2 laps of 60 s on the validation
    course), then 3 laps of the `test` course's track 1 — never seen in training — with help always on."""
    from .conftest import laps as drive_laps

    spec = get_spec("arta")
    demos = [d for k, name in enumerate(("train-corridor", "train-office", "train-apartment"))
             for d in drive_laps(name, 2, 150.0, 10 + k, spec)] + drive_laps("validation", 2, 60.0, 20, spec)
    root = build_dataset(demos, tmp_path / "dataset")
    train_glad(load_training_data(root), tmp_path / "glad", train_config=TrainConfig(max_epochs=10, patience=3))
    course, n = get_course("test"), 3
    lad = LearnedAssistant.from_run(tmp_path / "glad")
    seats = [Seat(driver="driver-3")] * n + [Seat(driver="driver-3", assistant=lad,
                                                  help_policy=HelpPolicy(kind="always"))] * n
    trace = Triad(course, spec, seats).run_lap(course.tracks[1], seed=0)
    lap_time = np.nan_to_num(lap_metrics(trace)["lap_time"], nan=600.0)
    unassisted, assisted = lap_time[:n], lap_time[n:]
    print(f"lap time unassisted {unassisted.mean():.1f} s {unassisted}, learned assistant {assisted.mean():.1f} s "
          f"{assisted}")
    assert assisted.mean() < 0.95 * unassisted.mean()


def test_lad_serve_offers_a_model_run_as_the_assistant_and_it_steers_when_asked(run, tmp_path):
    """The web app's assistant seat taken by a learned assistant (``lad serve --assistant model:RUN``), with a
    simulated driver-3 asking for help all the time: the commands come from the ONNX model."""
    from lad.apps.web.runtime import Roles, Teleop
    from lad.control.arbitration import Steering

    name = f"model:{run}"
    teleop = Teleop.build(course="test", track=1, models=[name], seed=0,
                          roles=Roles(driver="driver-3", assistant=name, help_policy="always"))
    try:
        ticks = [teleop.tick(100.0 + 0.1 * k) for k in range(30)]
    finally:
        teleop.close()
    steering = np.array([t.values["steering"][0] for t in ticks])
    assistant = np.array([t.values["assistant"][0, 0] for t in ticks])
    assert (steering == Steering.ASSISTANT).all()
    assert np.isfinite(assistant).all() and np.ptp(assistant) > 0  # the model's output, not a constant
    executed = np.array([t.values["executed"][0, 1] for t in ticks])
    arbitrated = np.array([t.values["arbitrated"][0, 1] for t in ticks])
    np.testing.assert_array_equal(arbitrated, assistant)  # ask-for-help: the angular command is the model's
    assert not np.array_equal(arbitrated, executed)
