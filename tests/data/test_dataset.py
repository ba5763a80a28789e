"""The LAD dataset: bag and trace give the same dataset, the runtime gives the same samples, splits by course,
statistics from the training split only, the on-disk layout readable with pyarrow alone."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from lad.core.errors import DatasetError
from lad.data.bag_reader import read_demonstration
from lad.data.dataset import DatasetConfig, LadDataset, SplitRule, build_dataset
from lad.data.demonstration import demonstration_from_trace
from lad.data.preprocess import PreprocessConfig, RuntimePreprocessor, invert_normalise, valid_average

ALL_TRAIN = SplitRule(train=("test",))


def _tables_equal(a, b):
    ta = pq.read_table(a / "data/chunk-000/file-000.parquet")
    tb = pq.read_table(b / "data/chunk-000/file-000.parquet")
    return ta.equals(tb)


def test_lap_to_bag_to_dataset_equals_the_dataset_built_straight_from_the_trace(tmp_path, trace, bags, spec):
    from_trace = build_dataset([demonstration_from_trace(trace, b, spec) for b in range(2)], tmp_path / "trace",
                               splits=ALL_TRAIN)
    from_bags = build_dataset([lambda p=p: read_demonstration(p) for p in bags], tmp_path / "bags", splits=ALL_TRAIN)
    assert _tables_equal(from_trace, from_bags)
    assert (from_trace / "meta/stats.json").read_text() == (from_bags / "meta/stats.json").read_text()
    info = json.loads((from_bags / "meta/info.json").read_text())
    assert info["fps"] == 10 and info["total_frames"] == int(trace.lap_ticks(0).sum() + trace.lap_ticks(1).sum())
    assert info["features"]["observation.scan"]["shape"] == [72]
    assert info["codebase_version"] == "v3.0" and info["splits"] == {"train": "0:2"}


def test_runtime_preprocessing_tick_by_tick_gives_the_datasets_samples(tmp_path, trace, spec):
    config = DatasetConfig(preprocess=PreprocessConfig(window=7))
    root = build_dataset([demonstration_from_trace(trace, 0, spec)], tmp_path / "ds", config=config, splits=ALL_TRAIN)
    samples = LadDataset(root).samples("train")
    ticks = np.flatnonzero(trace.lap_ticks(0))
    runtime = RuntimePreprocessor(config.preprocess, range_max=30.0)
    runtime.reset(1)
    for i, k in enumerate(ticks):
        out = runtime.step(trace.scan[k, :1], trace.executed[k, :1], trace.gaze[k, :1])
        np.testing.assert_array_equal(out["scan"][0], samples["observation.scan"][i])
        np.testing.assert_array_equal(out["driver"][0], samples["observation.driver"][i])
        np.testing.assert_array_equal(out["gaze"][0], samples["observation.gaze"][i])
    assert samples["observation.scan"].shape == (len(ticks), 7, 72)
    np.testing.assert_array_equal(samples["action"][:, 0], trace.assistant[ticks, 0, 0].astype(np.float32))


def test_weights_follow_the_help_flag(tmp_path, trace, spec):
    config = DatasetConfig(help_weight=4.0, no_help_weight=0.5)
    frames = LadDataset(build_dataset([demonstration_from_trace(trace, 0, spec)], tmp_path / "ds", config=config,
                                      splits=ALL_TRAIN)).frames()
    assert frames["help"].any() and not frames["help"].all()
    np.testing.assert_array_equal(frames["weight"], np.where(frames["help"], 4.0, 0.5).astype(np.float32))


def test_splits_are_by_course_and_statistics_never_see_validation_or_test(tmp_path, trace, spec):
    lap0, lap1 = (demonstration_from_trace(trace, b, spec) for b in range(2))
    train = dataclasses.replace(lap0, course="course-a")
    val = dataclasses.replace(lap1, course="course-b")
    rule = SplitRule(validation=("course-b",), test=("course-c",))
    first = build_dataset([val, train], tmp_path / "one", splits=rule)
    # Very different validation and test data must not move the statistics.
    loud = dataclasses.replace(val, assistant=dataclasses.replace(val.assistant, values=val.assistant.values * 0 + 1))
    test = dataclasses.replace(loud, course="course-c")
    second = build_dataset([train, loud, test], tmp_path / "two", splits=rule)
    assert json.loads((first / "meta/stats.json").read_text()) == json.loads((second / "meta/stats.json").read_text())
    ds = LadDataset(second)
    assert [e["split"] for e in ds.episodes] == ["train", "validation", "test"]
    assert ds.info["splits"] == {"train": "0:1", "validation": "1:2", "test": "2:3"}
    frames = ds.frames("train")
    stats = ds.stats["action"]
    assert stats["count"] == [len(frames["action"])]
    assert stats["mean"][0] == pytest.approx(float(frames["action"].astype(np.float64).mean()))
    assert set(ds.frames("validation")["task_index"]) != set(frames["task_index"])


def test_no_training_course_is_an_error_and_leaves_nothing(tmp_path, trace, spec):
    demo = demonstration_from_trace(trace, 0, spec)
    with pytest.raises(DatasetError, match="training split"):
        build_dataset([demo], tmp_path / "ds", splits=SplitRule(test=("test",)))
    assert list(tmp_path.iterdir()) == []


def test_built_in_courses_take_their_catalogue_role(tmp_path, trace, spec):
    demo = demonstration_from_trace(trace, 0, spec)
    root = build_dataset([dataclasses.replace(demo, course="train-office"), demo], tmp_path / "ds")
    assert [e["split"] for e in LadDataset(root).episodes] == ["train", "test"]


def test_valid_average_and_inversion():
    scan = np.full((1, 720), np.inf)
    scan[0, :5] = 1.0  # channels 0..4 and 715..719 form group 0 (centred straight ahead)
    scan[0, 715:] = np.nan
    scan[0, 100:110] = 0.1
    reduced = valid_average(scan, 72, 30.0)
    assert reduced[0, 0] == 1.0 and reduced[0, 1] == 30.0  # no valid reading: nominal max range
    features = invert_normalise(reduced, 30.0, 0.3)
    assert features[0, 1] == 0.0 and features[0, 10] == 1.0  # none in range -> 0; at or nearer than near -> 1
    assert 0.0 < features[0, 0] < 1.0
    assert np.all(np.diff(invert_normalise(np.linspace(0.3, 30, 50), 30.0, 0.3)) < 0)  # nearer reads higher


def test_a_directory_that_is_not_a_dataset_is_a_clear_error(tmp_path):
    with pytest.raises(DatasetError, match="not a LAD dataset"):
        LadDataset(tmp_path)


@pytest.mark.parametrize("deleted", ["data/chunk-000/file-000.parquet", "meta/episodes/chunk-000/file-000.parquet"])
def test_a_dataset_with_a_deleted_parquet_file_is_one_line_naming_it(tmp_path, trace, spec, capsys, deleted):
    from lad.apps.cli import main

    root = build_dataset([demonstration_from_trace(trace, 0, spec)], tmp_path / "ds", splits=ALL_TRAIN)
    (root / deleted).unlink()
    for command in (["dataset", "info", str(root)], ["dataset", "show", str(root), "--out", str(tmp_path / "s.png")],
                    ["train", str(root), "--model", "glad", "--out", str(tmp_path / "run")]):
        assert main(command) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "is incomplete" in err[0] and deleted in err[0], err


def test_the_intended_stick_becomes_the_privileged_column_beside_an_imperfect_assistants_target(tmp_path, spec):
    """LUPI's privileged signal: with the remote assistant (who must infer the goal) the target and the
    optimal command differ; the dataset keeps both, and the privileged one is never a model input."""
    from lad.agents.help_policy import HelpPolicy
    from lad.agents.remote_assistant import remote_assistant_factory
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.world.catalogue import get_course

    course = get_course("validation")
    seat = Seat(driver="driver-3", assistant="remote", help_policy=HelpPolicy(kind="always"))
    trace = Triad(course, spec, [seat], TriadConfig(max_lap_time=25.0),
                  make_remote=remote_assistant_factory(course, spec)).run_lap(course.tracks[1], seed=5)
    root = build_dataset([demonstration_from_trace(trace, 0, spec)], tmp_path / "ds",
                         splits=SplitRule(train=("validation",)))
    ds = LadDataset(root)
    ticks = np.flatnonzero(trace.lap_ticks(0))
    np.testing.assert_array_equal(ds.column("privileged.intended"), trace.intended[ticks, 0].astype(np.float32))
    assert ds.info["features"]["privileged.intended"]["shape"] == [2]
    assert not np.allclose(ds.column("privileged.intended")[:, 1], ds.column("action")[:, 0], atol=0.05)
    assert "privileged.intended" in ds.samples("train")  # per sample, its own frame's value ...
    assert ds.samples("train")["privileged.intended"].shape == (len(ticks), 2)  # ... not a window


def test_a_dataset_without_the_intended_stick_everywhere_has_no_privileged_column(tmp_path, trace, spec):
    with_it = demonstration_from_trace(trace, 0, spec)
    without = dataclasses.replace(demonstration_from_trace(trace, 1, spec), intended=None)
    ds = LadDataset(build_dataset([with_it, without], tmp_path / "ds", splits=ALL_TRAIN))
    assert "privileged.intended" not in ds.info["features"] and ds.info["lad"]["privileged"] == []
