"""A bag streamed tick by tick while driving (the lap's sink) holds the same messages as one written from
the finished trace."""

from __future__ import annotations

import pytest

from lad.agents.help_policy import HelpPolicy
from lad.core.errors import BagError
from lad.data.bag_reader import bag_info, open_bag
from lad.data.bag_sink import BagSink, StreamedLaps
from lad.data.bag_writer import BagRecorder, lap_metadata, record_lap, record_trace
from lad.triad.loop import Seat, Triad, TriadConfig


def _messages(path):
    with open_bag(path) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]


def test_a_streamed_bag_equals_the_bag_of_the_trace(tmp_path, trace, course, spec):
    # The conftest's trace: two laps of driver-3 with the simulated assistant, 12 s, seed 3.
    seats = [Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="threshold"))] * 2
    triad = Triad(course, spec, seats, TriadConfig(max_lap_time=12.0))
    with BagRecorder(tmp_path / "streamed", spec=spec, course=course, metadata=lap_metadata(trace, 1),
                     dt=trace.dt) as recorder:
        lap = triad.start_lap(course.tracks[1], seed=3, sink=BagSink(recorder, wheelchair=1))
        while not lap.done:
            lap.step()
    written = record_lap(trace, 1, tmp_path / "from-trace", spec=spec, course=course)
    streamed, expected = _messages(tmp_path / "streamed"), _messages(written)
    assert len(streamed) == len(expected) > 100
    assert {topic for topic, _, _ in streamed} >= {"/scan", "/joy", "/joy_assist", "/plan", "/goal", "/cmd_vel"}
    assert streamed == expected


def test_streamed_laps_write_one_bag_a_wheelchair_with_the_trace_bags_messages_and_metadata(tmp_path, trace, course,
                                                                                             spec):
    seats = [Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="threshold"))] * 2
    triad = Triad(course, spec, seats, TriadConfig(max_lap_time=12.0))
    with StreamedLaps(tmp_path / "run", 2, spec=spec, course=course, metadata={"lad.seed": "3"}) as bags:
        lap = triad.start_lap(course.tracks[1], seed=3, sink=bags.sink)
        while not lap.done:
            lap.step()
        bags.finish(lap.trace())
    assert bags.paths == [tmp_path / "run" / "lap-1", tmp_path / "run" / "lap-2"]
    expected = record_trace(trace, tmp_path / "from-trace", spec=spec, course=course, metadata={"lad.seed": "3"})
    for streamed, written in zip(bags.paths, expected, strict=True):
        assert _messages(streamed) == _messages(written)
        assert bag_info(streamed).custom == bag_info(written).custom


def test_an_interrupted_streamed_drive_leaves_readable_bags_marked_incomplete(tmp_path, course, spec):
    triad = Triad(course, spec, [Seat(driver="driver-3")], TriadConfig(max_lap_time=12.0))
    with pytest.raises(KeyboardInterrupt), StreamedLaps(tmp_path / "lap", 1, spec=spec, course=course) as bags:
        lap = triad.start_lap(course.tracks[1], seed=0, sink=bags.sink)
        for _ in range(30):
            lap.step()
        raise KeyboardInterrupt
    info = bag_info(tmp_path / "lap")
    assert info.custom["lad.complete"] == "false" and info.topics["/scan"].count == 30
    with pytest.raises(BagError, match="exists already"):
        StreamedLaps(tmp_path / "lap", 1, spec=spec, course=course)
