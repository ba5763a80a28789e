"""Corrections as demonstrations: the takeover spans of a lap become episodes of the dataset, tagged with their
round, weighted, with their history at weight 0, aggregated with the round-0 demonstrations."""

import numpy as np
import pytest

from lad.agents.assistant import SimulatedAssistant
from lad.agents.help_policy import HelpPolicy
from lad.control.arbitration import ArbitrationConfig
from lad.core.errors import DatasetError
from lad.data.corrections import (
    correction_segments,
    read_corrections,
    takeover_spans,
    write_corrections,
)
from lad.data.dataset import LadDataset, SplitRule, build_dataset
from lad.data.demonstration import demonstration_from_trace
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.triad.overseer import Overseer
from lad.world.catalogue import get_course


class _Mirror:
    name = "mirror"

    def reset(self, batch_size, rng):
        pass

    def act(self, observation):
        return -observation.intended[:, 1]


@pytest.fixture(scope="module")
def overseen():
    spec = get_spec("arta")
    overseer = Overseer(_Mirror(), SimulatedAssistant())
    triad = Triad(get_course("train-apartment"), spec,
                  [Seat(driver="driver-1", assistant=overseer, help_policy=HelpPolicy(kind="always"))],
                  TriadConfig(arbitration=ArbitrationConfig(mode="takeover"), max_lap_time=25.0))
    trace = triad.run_lap((10, 1, 2), seed=3)
    plain = Triad(get_course("train-apartment"), spec,
                  [Seat(driver="driver-1", assistant="simulated", help_policy=HelpPolicy(kind="always"))],
                  TriadConfig(max_lap_time=10.0)).run_lap((10, 1, 2), seed=4)
    return trace, overseer.takeover_log(), plain, spec


def test_spans_are_the_runs_of_takeover():
    time = np.arange(8) * 0.1
    spans = takeover_spans(np.array([0, 1, 1, 0, 0, 1, 1, 1], bool), time)
    assert spans == [[pytest.approx(0.1), pytest.approx(0.2)], [pytest.approx(0.5), pytest.approx(0.7)]]
    assert takeover_spans(np.zeros(3, bool), time[:3]) == []


def test_corrections_appear_in_the_aggregated_dataset_with_their_round(overseen, tmp_path):
    trace, log, plain, spec = overseen
    ticks = np.flatnonzero(trace.lap_ticks(0))
    spans = takeover_spans(log[ticks, 0], trace.time[ticks])
    assert spans, "the mirrored model was never taken over"
    demo = demonstration_from_trace(trace, 0, spec)
    segments = correction_segments(demo, spans, round_index=2, weight=3.0, context=1.9)
    assert len(segments) == len(spans)
    round0 = demonstration_from_trace(plain, 0, spec)
    out = build_dataset([round0, lambda: segments], tmp_path / "ds", splits=SplitRule(train=("train-apartment",)))
    ds = LadDataset(out)
    rounds = [e["round"] for e in ds.episodes]
    assert rounds == [0] + [2] * len(spans)
    weight, help_on = ds.column("weight"), ds.column("help")
    episode = ds.column("episode_index")
    assert (weight[episode == 0] > 0).all()  # round 0: help 10, no help 1
    taken_frames = 0
    for k, (t0, _end) in enumerate(spans, start=1):
        mine = episode == k
        stamps = ds.column("timestamp")[mine]
        w = weight[mine]
        context = stamps < stamps[0] + (t0 - max(0.0, t0 - 1.9)) - 1e-6
        assert (w[context] == 0).all()  # the history before the takeover teaches nothing
        assert (w[~context] == 3.0 * 10.0).all() and help_on[mine][~context].all()  # help weight × round weight
        taken_frames += int((~context).sum())
    # Every takeover tick became exactly one weighted frame.
    assert taken_frames == int(log[ticks, 0].sum())
    # The target of a correction frame is the demonstrator's stick (the simulated assistant's intended one).
    corrected = weight > 3.0 * 10.0 - 1e-6
    action, intended = ds.column("action")[corrected, 0], ds.column("privileged.intended")[corrected, 1]
    np.testing.assert_allclose(action, intended, atol=1e-6)


def test_corrections_file_roundtrip_and_errors(tmp_path):
    write_corrections(tmp_path, {"lap-1": [[1.0, 2.0]]}, round_index=1, weight=1.0, context=1.9)
    assert read_corrections(tmp_path)["bags"] == {"lap-1": [[1.0, 2.0]]}
    with pytest.raises(DatasetError, match="missing"):
        read_corrections(tmp_path / "none")
