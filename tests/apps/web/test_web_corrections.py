"""`lad serve --corrections`: a person at the assistant's page corrects the assistant in the seat, on a made-up
clock. Who leads, what is recorded (in the format `lad corrections retrain` reads), the failsafe, the errors."""

import json

import numpy as np
import pytest

from lad.agents.assistant import SimulatedAssistant
from lad.apps.cli import main
from lad.apps.web.corrections import CorrectionRecorder
from lad.apps.web.runtime import Roles, Teleop
from lad.apps.web.security import InputMessage
from lad.control.arbitration import Steering
from lad.core.errors import InputError
from lad.data.bag_reader import read_demonstration
from lad.data.corrections import correction_sources, read_corrections
from lad.triad.loop import Triad, TriadConfig
from lad.world.catalogue import get_course

# The assistant being corrected: any assistant serves (what is tested is the person's part); the CLI loads a
# GLAD run as model:RUN, and the browser test corrects one.
MODEL = "model:stand-in"


def teleop_in(directory, **recorder):
    course = get_course("train-apartment")
    models = {MODEL: SimulatedAssistant()}
    roles = Roles(driver="driver-1", assistant=MODEL, help_policy="always")
    from lad.sim.spec_yaml import get_spec

    triad = Triad(course, get_spec("arta"), [roles.seat(models)], TriadConfig())
    corrections = CorrectionRecorder(directory, round_index=recorder.pop("round_index", 1), model=MODEL, **recorder)
    teleop = Teleop(triad, course.tracks[1], roles=roles, models=models, corrections=corrections)
    teleop.claim("assistant", 7)
    return teleop


class Supervisor:
    """The assistant's page: answers every tick 10 ms later with the stick ``script(k)`` gives for tick k (at
    rest first, as a real page: the dead-man switch wants that)."""

    def __init__(self, teleop, script):
        self.teleop, self.script, self.now, self.k = teleop, script, 100.0, 0
        self.quiet = False

    def ticks(self, n):
        out = []
        for _ in range(n):
            tick = self.teleop.tick(self.now)
            self.teleop.sent(tick, self.now)
            if not self.quiet:
                stick, switch = self.script(self.k)
                self.teleop.assistant_input(InputMessage(tick.index, stick, takeover=switch), self.now + 0.01, 7)
            out.append((tick, json.loads(self.teleop.tick_messages(tick)["assistant"])))
            self.now += 0.1
            self.k += 1
        return out


def test_a_person_who_never_takes_over_records_no_corrections(tmp_path):
    teleop = teleop_in(tmp_path / "round-1")
    rest_noise = np.random.default_rng(0).uniform(-0.08, 0.08, size=(120, 2))  # a gamepad's stick at rest
    ticks = Supervisor(teleop, lambda k: (tuple(rest_noise[k]), False)).ticks(120)
    teleop.close()
    assert all(m["supervision"]["lead"] == "model" for _, m in ticks)
    assert all(t.values["steering"][0] == Steering.ASSISTANT for t, _ in ticks[5:])  # the model assisted
    assert ticks[-1][1]["supervision"]["fraction"] == 0.0 and ticks[-1][1]["supervision"]["takeovers"] == 0
    found = read_corrections(tmp_path / "round-1")
    assert found["round"] == 1 and found["bags"] == {"web-001": []}  # the run was kept (the chair moved)
    assert (tmp_path / "round-1" / "web-001").is_dir()
    assert correction_sources(tmp_path / "round-1") == []


def test_moving_the_stick_takes_over_and_is_recorded_as_a_correction(tmp_path):
    """Ticks 30..49 the person steers hard right: from the first of them they lead on both axes, the bag's
    assistant stick is theirs, and the span (2 s) becomes one correction episode of round 2."""
    teleop = teleop_in(tmp_path / "round-2", round_index=2)
    right = (0.4, -1.0)
    ticks = Supervisor(teleop, lambda k: (right if 30 <= k < 50 else (0.0, 0.0), False)).ticks(90)
    teleop.close()
    lead = [m["supervision"]["lead"] == "person" for _, m in ticks]
    # Its input after tick k counts from tick k + 1; 0.2 s of grace after letting go, then the model again.
    assert lead.index(True) == 31 and lead[31:52] == [True] * 21 and not any(lead[52:])
    assert all(np.allclose(t.values["arbitrated"][0], right) for t, _ in ticks[31:51])
    last = ticks[-1][1]["supervision"]
    assert last["takeovers"] == 1 and last["corrections"] == 1 and 0 < last["fraction"] < 0.3
    summary = teleop.corrections.summary()
    assert "corrections: 1 of round 2" in summary and "lad corrections retrain" in summary
    spans = read_corrections(tmp_path / "round-2")["bags"]["web-001"]
    assert spans == [[pytest.approx(3.1), pytest.approx(5.0)]]  # first tick led to the last tick engaged
    demo = read_demonstration(tmp_path / "round-2" / "web-001")
    assert demo.metadata["lad.round"] == "2" and demo.metadata["lad.demonstrator"] == "person"
    (segments,) = [source() for source in correction_sources(tmp_path / "round-2")]
    (episode,) = segments
    assert episode.metadata["lad.round"] == "2"
    assert list(episode.weight.values) == [0.0, 1.0]  # the context before it, then the span
    in_span = episode.assistant.stamps >= episode.weight.stamps[-1]
    assert np.allclose(episode.assistant.values[in_span], right[1])  # the person's angular stick


def test_the_take_over_switch_holds_the_lead_with_the_stick_at_rest(tmp_path):
    teleop = teleop_in(tmp_path / "c")
    ticks = Supervisor(teleop, lambda k: ((0.0, 0.0), 20 <= k < 40)).ticks(60)
    teleop.close()
    held = ticks[25:40]
    assert all(m["supervision"]["lead"] == "person" and m["takeover"] for _, m in held)
    assert all(np.all(t.values["arbitrated"][0] == 0) for t, _ in held)  # the person says: stop
    assert read_corrections(tmp_path / "c")["bags"]["web-001"] == [[pytest.approx(2.1), pytest.approx(4.0)]]


def test_a_quiet_page_loses_the_lead_and_the_model_assists(tmp_path):
    teleop = teleop_in(tmp_path / "c")
    page = Supervisor(teleop, lambda k: ((0.0, 0.0) if k < 10 else (0.3, 1.0), False))
    page.ticks(20)
    assert teleop.corrections.leading
    page.quiet = True
    after = page.ticks(8)
    lead = [m["supervision"]["lead"] for _, m in after]
    assert lead[-3:] == ["model"] * 3 and after[-1][1]["failsafe"]["assistant_stale"]
    assert teleop.stale_at("assistant") is not None  # the server's failsafe timer watches the supervisor too
    assert after[-1][0].values["steering"][0] == Steering.ASSISTANT  # the model goes on assisting
    teleop.close()
    assert len(read_corrections(tmp_path / "c")["bags"]["web-001"]) == 1


def test_the_model_keeps_the_assistants_seat(tmp_path):
    teleop = teleop_in(tmp_path / "c")
    with pytest.raises(InputError, match="model being corrected"):
        teleop.set_roles(teleop.roles_from({"assistant": "simulated"}))
    assert teleop.choices()["assistants"] == [MODEL]
    teleop.set_roles(teleop.roles_from({"driver": "driver-2"}))  # the driver may change: a new bag
    teleop.close()


def test_a_directory_of_another_round_is_refused(tmp_path):
    CorrectionRecorder(tmp_path / "c", round_index=1, model=MODEL)
    with pytest.raises(InputError, match="round 1"):
        CorrectionRecorder(tmp_path / "c", round_index=2, model=MODEL)
    again = CorrectionRecorder(tmp_path / "c", round_index=1, model=MODEL)  # the same round goes on
    assert again.spans == {}


@pytest.mark.parametrize("case", ["no model", "unwritable", "record elsewhere"])
def test_lad_serve_corrections_errors_are_one_line(tmp_path, capsys, case):
    (tmp_path / "file").write_text("not a directory")
    args = {"no model": ["--corrections", str(tmp_path / "c")],
            "unwritable": ["--assistant", "model:out/runs/none", "--corrections", str(tmp_path / "file" / "c")],
            "record elsewhere": ["--assistant", "model:" + str(tmp_path / "none"), "--corrections",
                                 str(tmp_path / "c"), "--record", str(tmp_path / "r")]}[case]
    assert main(["serve", "--port", "0", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: "), err
    expected = {"no model": "--assistant", "unwritable": "--corrections", "record elsewhere": "--record"}[case]
    assert expected in err, err
