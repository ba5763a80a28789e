"""The teleoperation run without the web, on a made-up clock: failsafes, roles, messages, recording."""

import json

import numpy as np
import pytest

from lad.apps.web.runtime import Roles, Teleop
from lad.apps.web.security import InputMessage
from lad.control.arbitration import Steering
from lad.core.errors import InputError


@pytest.fixture(scope="module")
def teleop(tmp_path_factory):
    out = tmp_path_factory.mktemp("web") / "bags"
    teleop = Teleop.build(course="test", track=1, roles=Roles(driver="person", assistant="person"), record=out)
    yield teleop
    teleop.close()


class Pages:
    """Two pages that answer every tick at once (a 10 ms round trip) until told to go quiet. Like a real page,
    each first sends its stick at rest (the dead-man switch wants that before a stick moves the chair)."""

    def __init__(self, teleop):
        self.teleop, self.now = teleop, 100.0
        self.driver, self.assistant = (1.0, 0.0), (0.3, 0.8)
        self.help, self.takeover = False, False
        self.driver_on = self.assistant_on = True
        self.teleop.claim("driver", 1)
        self.teleop.claim("assistant", 2)
        self.at_rest = True  # the next replies are the sticks at rest

    def tick(self):
        tick = self.teleop.tick(self.now)
        self.teleop.sent(tick, self.now)
        reply = self.now + 0.01
        driver, assistant = ((0.0, 0.0), (0.0, 0.0)) if self.at_rest else (self.driver, self.assistant)
        self.at_rest = False
        if self.driver_on:
            self.teleop.driver_input(InputMessage(tick.index, driver, help=self.help), reply, 1)
        if self.assistant_on:
            self.teleop.assistant_input(InputMessage(tick.index, assistant, takeover=self.takeover), reply, 2)
        self.now += 0.1
        return tick.values


def test_a_quiet_driver_stops_the_wheelchair(teleop):
    teleop.new_run()
    pages = Pages(teleop)
    first = pages.tick()
    assert teleop.failsafe["driver_stale"] and np.all(first["command"][0] == 0)  # nothing received yet
    for _ in range(15):
        v = pages.tick()
    assert not teleop.failsafe["driver_stale"] and v["command"][0, 0] > 0  # driving (slowed by the safety layer)
    pages.driver_on = False
    stale = []
    for _ in range(6):
        v = pages.tick()
        stale.append(teleop.failsafe["driver_stale"])
    assert stale[:2] == [False, False] and all(stale[3:])  # 0.3 s after its last input
    assert np.all(v["command"][0] == 0)


def test_after_a_failsafe_stop_the_stick_must_come_back_to_neutral(teleop):
    """A dead-man switch: a page frozen with a key held down (SIGSTOP) and then resumed does not drive again
    until its stick has been at rest once."""
    teleop.new_run()
    pages = Pages(teleop)
    for _ in range(4):  # a short drive: the wall ahead stays beyond the safety layer's reach
        v = pages.tick()
    assert v["command"][0, 0] > 0
    pages.driver_on = False  # frozen
    for _ in range(5):
        v = pages.tick()
    assert teleop.failsafe["driver_stale"] and np.all(v["command"][0] == 0)
    pages.driver_on = True  # resumed, the key still held
    pages.tick()  # its first reply comes after this tick
    for _ in range(10):
        v = pages.tick()
        assert not teleop.failsafe["driver_stale"] and teleop.failsafe["driver_latched"]
        assert np.all(v["intended"][0] == 0) and np.all(v["command"][0] == 0)
    pages.at_rest = True  # the key released once
    for _ in range(10):
        v = pages.tick()
    assert not teleop.failsafe["driver_latched"] and v["intended"][0, 0] == 1.0 and v["command"][0, 0] > 0


def test_the_failsafe_deadline_is_300_ms_after_the_tick_the_input_had_seen(teleop):
    teleop.new_run()
    pages = Pages(teleop)
    assert teleop.stale_at("driver") is None  # nothing received yet
    pages.tick()
    last = pages.now - 0.1  # the tick the reply named was sent then
    assert teleop.stale_at("driver") == pytest.approx(last + 0.3)
    assert teleop.stale_at("assistant") == pytest.approx(last + 0.3)
    teleop.set_roles(Roles(driver="driver-3", assistant="person"))
    assert teleop.stale_at("driver") is None  # a simulated driver has no link to lose
    teleop.set_roles(Roles(driver="person", assistant="person"))


def test_a_run_in_which_the_wheelchair_never_moved_is_not_kept(tmp_path):
    out = tmp_path / "bags"
    teleop = Teleop.build(course="test", track=1, roles=Roles(driver="person", assistant="simulated"), record=out)
    try:
        for run in range(5):  # nobody drives: every tick is stopped by the failsafe
            for k in range(3):
                teleop.tick(10.0 * run + 0.1 * k)
            teleop.new_run()
        teleop.set_roles(Roles(driver="driver-3", assistant="simulated"))
        for k in range(20):
            teleop.tick(100.0 + 0.1 * k)
        teleop.new_run()  # a run with a moving wheelchair: kept
        teleop.new_run()  # and one without a single tick: not kept
    finally:
        teleop.close()  # the open run, without a tick: not kept either
    assert [p.name for p in out.iterdir()] == [teleop.bags[0].name] and len(teleop.bags) == 1
    assert teleop.dropped_bags == 8  # the first run, 5 stopped ones, the one before the change of roles, 2 at the end


def test_a_quiet_assistant_loses_their_say_and_the_driver_keeps_control(teleop):
    teleop.new_run()
    pages = Pages(teleop)
    pages.help = True
    for _ in range(5):
        v = pages.tick()
    assert v["steering"][0] == Steering.ASSISTANT and v["arbitrated"][0, 1] == pytest.approx(0.8)
    pages.assistant_on = False
    for _ in range(5):
        v = pages.tick()
    assert teleop.failsafe["assistant_stale"] and not teleop.failsafe["driver_stale"]
    assert v["steering"][0] == Steering.DRIVER and not v["help"][0]
    np.testing.assert_array_equal(v["arbitrated"][0], [1.0, 0.0])  # the driver's own stick


def test_only_the_seats_newest_page_counts(teleop):
    teleop.new_run()
    pages = Pages(teleop)
    pages.tick()
    teleop.claim("driver", 3)  # a second driver page opened: the first one no longer drives
    tick = teleop.tick(pages.now)
    teleop.sent(tick, pages.now)
    assert not teleop.driver_input(InputMessage(tick.index, (1.0, 0.0)), pages.now + 0.01, 1)
    assert teleop.driver_input(InputMessage(tick.index, (1.0, 0.0)), pages.now + 0.01, 3)


def test_roles_are_checked_and_changed_while_driving(teleop):
    with pytest.raises(InputError, match="assistant"):
        teleop.roles_from({"assistant": "model:/etc"})  # only the models lad serve was given
    with pytest.raises(InputError, match="driver"):
        teleop.roles_from({"driver": "nobody"})
    teleop.set_roles(teleop.roles_from({"driver": "driver-3", "assistant": "simulated", "help_policy": "always"}))
    moving = []
    for k in range(10):
        v = teleop.tick(500.0 + 0.1 * k).values
        moving.append(np.any(v["command"][0] != 0))
    assert v["steering"][0] == Steering.ASSISTANT and any(moving)  # simulated: no failsafe holds it
    assert teleop.lap.seats[0].driver == "driver-3"
    teleop.set_roles(Roles(driver="person", assistant="person"))


def test_messages_show_the_assistant_only_what_the_robot_senses(teleop):
    tick = teleop.tick(600.0)
    messages = teleop.tick_messages(tick)
    assistant, driver = json.loads(messages["assistant"]), json.loads(messages["driver"])
    assert "goal" not in assistant and "goal" in driver
    scan = np.frombuffer(__import__("base64").b64decode(assistant["scan"]), dtype="<f4")
    np.testing.assert_array_equal(scan, tick.values["scan"][0].astype(np.float32))  # float32, as bags keep it
    hello = json.loads(teleop.hello("assistant"))
    assert "segments" not in hello and "goals" not in hello
    assert "segments" in json.loads(teleop.hello("driver"))
    picture = json.loads(teleop.map_message(force=True))
    assert picture["type"] == "map" and picture["mode"] == "scan"
    assert teleop.scan_map.grey().min() < 100  # walls seen from the scans are in the map


def test_recorded_runs_build_a_dataset(teleop, tmp_path):
    from lad.data.bag_reader import read_demonstration
    from lad.data.dataset import LadDataset, SplitRule, build_dataset

    teleop.new_run()
    teleop.set_roles(Roles(driver="driver-3", assistant="simulated", help_policy="threshold"))
    for k in range(40):
        teleop.tick(700.0 + 0.1 * k)
    bag = teleop.bags[-1]
    teleop.new_run()  # closes the bag
    demo = read_demonstration(bag)
    assert demo.metadata["lad.source"] == "lad serve" and demo.metadata["lad.driver"] == "driver-3"
    out = build_dataset([demo], tmp_path / "dataset", splits=SplitRule(train=("test",)))
    ds = LadDataset(out)
    assert ds.info["total_episodes"] == 1 and ds.info["total_frames"] >= 35


def test_a_dataset_build_skips_an_empty_bag_with_a_warning(teleop, tmp_path):
    from lad.data.bag_reader import read_demonstration
    from lad.data.bag_writer import BagRecorder
    from lad.data.dataset import LadDataset, SplitRule, build_dataset

    teleop.new_run()
    teleop.set_roles(Roles(driver="driver-3", assistant="simulated", help_policy="threshold"))
    for k in range(30):
        teleop.tick(800.0 + 0.1 * k)
    bag = teleop.bags[-1]
    teleop.new_run()
    empty = tmp_path / "web-empty"  # what a run stopped before its first tick leaves
    BagRecorder(empty, spec=teleop.triad.spec, course=teleop.triad.course, metadata={"lad.source": "lad serve"},
                dt=0.1).open().close()
    sources = [lambda p=p: read_demonstration(p) for p in (empty, bag)]
    with pytest.warns(UserWarning, match=r"skipped .*web-empty.*has no messages \(an empty bag\)"):
        out = build_dataset(sources, tmp_path / "dataset", splits=SplitRule(train=("test",)))
    assert LadDataset(out).info["total_episodes"] == 1


@pytest.fixture
def full_disk(tmp_path):
    """A 512 KiB tmpfs (root only: skipped elsewhere), unmounted afterwards."""
    import subprocess

    mount = tmp_path / "small"
    mount.mkdir()
    made = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=512k", "tmpfs", str(mount)], capture_output=True)
    if made.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here ({made.stderr.decode().strip()})")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def test_a_full_disk_stops_the_recording_says_so_and_the_drive_goes_on(full_disk, caplog):
    teleop = Teleop.build(course="test", track=1, roles=Roles(driver="driver-3", assistant="simulated"),
                          record=full_disk / "bags")
    try:
        with caplog.at_level("ERROR", logger="lad.serve"):
            for k in range(3000):  # bounded: 512 KiB fill within a few hundred ticks
                tick = teleop.tick(0.1 * k)
                if teleop.recording_error:
                    break
            assert teleop.recording is None and "No space left on device" in teleop.recording_error
            assert str(teleop.bags[0]) in teleop.recording_error
            for k in range(20):  # still driving, nothing raised, no traceback per tick
                tick = teleop.tick(400.0 + 0.1 * k)
        message = json.loads(teleop.tick_messages(tick)["assistant"])
        assert message["recording"] is None and message["recording_error"].startswith("recording stopped: web-001")
        assert str(full_disk) not in message["recording_error"]  # no path for pages without the token
        assert len(caplog.records) == 1 and caplog.records[0].exc_info is None  # one line, not a traceback
    finally:
        teleop.close()
