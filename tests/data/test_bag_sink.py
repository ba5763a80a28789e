"""A bag streamed tick by tick while driving (the session's sink) holds the same messages as one written from
the finished trace."""

from __future__ import annotations

from lad.agents.help_policy import HelpPolicy
from lad.data.bag_reader import open_bag
from lad.data.bag_sink import BagSink
from lad.data.bag_writer import BagRecorder, lap_metadata, record_lap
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
        session = triad.start_lap(course.tracks[1], seed=3, sink=BagSink(recorder, wheelchair=1))
        while not session.done:
            session.step()
    written = record_lap(trace, 1, tmp_path / "from-trace", spec=spec, course=course)
    streamed, expected = _messages(tmp_path / "streamed"), _messages(written)
    assert len(streamed) == len(expected) > 100
    assert {topic for topic, _, _ in streamed} >= {"/scan", "/joy", "/joy_assist", "/plan", "/goal", "/cmd_vel"}
    assert streamed == expected
