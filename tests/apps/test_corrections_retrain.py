"""``lad corrections retrain``: recorded corrections and earlier demonstrations become the next model's dataset
(corrections tagged with their round) and the next model starts from the corrected one's weights."""

import numpy as np

from lad.agents.assistant import SimulatedAssistant
from lad.agents.help_policy import HelpPolicy
from lad.apps.cli import main
from lad.control.arbitration import ArbitrationConfig
from lad.data.bag_reader import read_demonstration
from lad.data.bag_writer import record_trace
from lad.data.corrections import takeover_spans, write_corrections
from lad.data.dataset import LadDataset, build_dataset
from lad.learn.inputs import load_training_data
from lad.learn.run import read_params
from lad.learn.train import TrainConfig, train_glad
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


def _record(course, track, path, seconds, seed, assistant="simulated", mode="ask_for_help"):
    spec = get_spec("arta")
    triad = Triad(get_course(course), spec, [Seat(driver="driver-1", assistant=assistant,
                                                 help_policy=HelpPolicy(kind="always"))],
                  TriadConfig(arbitration=ArbitrationConfig(mode=mode), max_lap_time=seconds))
    trace = triad.run_lap(track, seed=seed)
    return trace, record_trace(trace, path, spec=spec, course=get_course(course), names=["lap-1"])[0]


def test_retrain_builds_the_next_model_from_corrections(tmp_path):
    base = tmp_path / "base"
    for k, (course, track) in enumerate([("train-apartment", (10, 1, 2)), ("validation", (1, 2)),
                                         ("test", (12, 1))]):
        _record(course, track, base / course, 10.0, k)
    first = build_dataset([lambda b=b: read_demonstration(b) for b in sorted(base.glob("*/lap-1"))],
                          tmp_path / "first")
    run = tmp_path / "model"
    # A model barely moved from its initial weights (seed 1), so a warm start is told apart from a fresh draw.
    train_glad(load_training_data(first), run, train_config=TrainConfig(max_epochs=1, patience=1, seed=1,
                                                                        learning_rate=1e-9))
    overseer = Overseer(_Mirror(), SimulatedAssistant())
    trace, _ = _record("train-apartment", (10, 1, 2), tmp_path / "corrections", 20.0, 7, overseer, "takeover")
    spans = takeover_spans(overseer.takeover_log()[:, 0], trace.time)
    assert spans
    write_corrections(tmp_path / "corrections", {"lap-1": spans}, round_index=1, weight=2.0, context=1.9)
    old = read_params(run)[0]
    drift = {}
    for how in ("warm", "scratch"):
        out = tmp_path / how
        assert main(["corrections", "retrain", str(tmp_path / "corrections"), "--base", str(base), "--model",
                     str(run), "--out", str(out), "--seed", "2", *(["--scratch"] if how == "scratch" else [])]) == 0
        ds = LadDataset(out / "dataset")
        assert {e["round"] for e in ds.episodes} == {0, 1}
        assert sum(e["round"] == 1 for e in ds.episodes) == len(spans)
        assert (out / "run" / "model.onnx").is_file()
        new = read_params(out / "run")[0]
        drift[how] = max(float(np.abs(new[k] - old[k]).max()) for k in old)
    assert drift["warm"] < 1e-5 < drift["scratch"]  # the next model started from the corrected one's weights


def test_retrain_without_corrections_is_one_line(tmp_path, capsys):
    (tmp_path / "c").mkdir()
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "config.yaml").write_text("model: glad\n")
    code = main(["corrections", "retrain", str(tmp_path / "c"), "--base", str(tmp_path), "--model", str(tmp_path / "m"),
                 "--out", str(tmp_path / "o")])
    assert code != 0
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "corrections.json" in err
