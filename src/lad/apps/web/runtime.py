"""The server side of a teleoperation run, without the web: one wheelchair, who sits in its seats, the
people's latest inputs with their failsafes, the scan-built map, the recording, and each tick's messages.

:class:`Teleop` is driven by the server's tick loop (:meth:`Teleop.tick`, 10 times a second) and by the pages'
messages (:meth:`Teleop.driver_input`, :meth:`Teleop.assistant_input`); it never reads a clock itself, so a
test steps it with made-up times.
"""

from __future__ import annotations

import base64
import json
import logging
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from lad.agents.disabilities import get_disability, list_disabilities
from lad.agents.disability_yaml import is_disability_file
from lad.agents.help_policy import POLICIES, HelpPolicy
from lad.apps.web.corrections import CorrectionRecorder
from lad.apps.web.scanmap import ScanMap, grey_png, occupancy_grey
from lad.apps.web.security import InputMessage, LinkMonitor
from lad.core.errors import InputError, LadError
from lad.triad.loop import OPTIMAL, Seat, SeatInput, Tick, Triad, TriadConfig

PERSON = "person"
BUILT_IN_ASSISTANTS = ("none", "simulated", "remote")
MAP_EVERY = 10  # ticks between pictures of the scan-built map (1 s)
NEUTRAL = 0.1  # largest |axis| of a stick at rest: a gamepad's rest noise stays below it
log = logging.getLogger("lad.serve")


@dataclass(frozen=True, kw_only=True)
class Roles:
    """Who sits where.

    Args:
        driver: ``"person"`` (a page's stick) or a simulated driver driving on its own (``"optimal"``, a
            disability of ``lad disability list`` or a disability file ``NAME.yaml``).
        disability: the impairment a person's stick goes through (``"optimal"``: none), as the thesis imposed
            a simulated impairment on a real joystick.
        assistant: ``"person"`` (a page's stick), ``"none"``, ``"simulated"``, ``"remote"`` or ``"model:RUN"``.
        help_policy: when a simulated driver asks for help (``always``, ``never``, ``threshold``).
    """

    driver: str = PERSON
    disability: str = OPTIMAL
    assistant: str = "simulated"
    help_policy: str = "threshold"

    def check(self, models: Mapping[str, object]) -> Roles:
        """``self`` if every name is known; raises :class:`InputError` naming the bad one and the choices."""
        drivers = [PERSON, OPTIMAL, *list_disabilities()]
        for role, value, choices in (("driver", self.driver, drivers), ("disability", self.disability, drivers[1:])):
            if is_disability_file(value):
                get_disability(value)  # a missing or malformed file fails here, naming its field
            elif value not in choices:
                raise InputError("roles", role, value, "one of " + ", ".join(choices) + ", or a disability file "
                                 "(NAME.yaml)")
        assistants = [PERSON, *BUILT_IN_ASSISTANTS, *models]
        if self.assistant not in assistants:
            raise InputError("roles", "assistant", self.assistant, "one of " + ", ".join(assistants))
        if self.help_policy not in POLICIES:
            raise InputError("roles", "help_policy", self.help_policy, "one of " + ", ".join(POLICIES.names()))
        return self

    def seat(self, models: Mapping[str, object]) -> Seat:
        """The triad's seat for these roles (a person's parts are filled in each tick by :class:`SeatInput`)."""
        driver = self.disability if self.driver == PERSON else self.driver
        if self.assistant == PERSON:
            assistant = "none"
        else:
            assistant = models.get(self.assistant, self.assistant)
        return Seat(driver=driver, assistant=assistant, help_policy=HelpPolicy(kind=self.help_policy))

    def as_dict(self) -> dict[str, str]:
        """For messages and bag metadata."""
        return {"driver": self.driver, "disability": self.disability, "assistant": self.assistant,
                "help_policy": self.help_policy}


def stick_neutral(stick: tuple[float, float]) -> bool:
    """Whether a stick is at rest (every axis within :data:`NEUTRAL` of 0)."""
    return max(abs(stick[0]), abs(stick[1])) <= NEUTRAL


@dataclass
class _Person:
    """A seat's person: their latest stick and buttons, and how fresh they are.

    ``latched`` is the dead-man switch: set whenever the seat's link is stale (a new page, a page that went
    quiet or lagged); while it is set the person's stick counts as neutral, and it clears only when the page
    sends a stick at rest. So a key held down while a browser froze does not drive the chair on its resumption.
    """

    link: LinkMonitor = field(default_factory=LinkMonitor)
    stick: tuple[float, float] = (0.0, 0.0)
    help: bool = False
    assistance: bool = True
    takeover: bool = False
    owner: int | None = None  # the connection whose inputs count (the newest page for this seat)
    latched: bool = True


def _floats(values, digits: int = 4) -> list:
    return [round(float(v), digits) for v in np.asarray(values).reshape(-1)]


def scan_base64(scan: np.ndarray) -> str:
    """A merged scan ``(720,)`` as base64 float32 little-endian (``inf``/``nan`` kept; JSON has neither)."""
    return base64.b64encode(np.asarray(scan, dtype="<f4").tobytes()).decode()


class Teleop:
    """One wheelchair's run for the web: a :class:`~lad.triad.loop.Triad` lap stepped tick by tick.

    Args:
        triad: a triad of one seat (its course, wheelchair and settings).
        track: the goal ids the drive starts on; after them, random goals (free driving, endless).
        roles: who sits where at the start.
        models: learned assistants the roles may name, by name (``"model:RUN"`` -> assistant).
        seed: the run's seed.
        map_mode: ``"scan"`` (the assistant's map built from the scans) or ``"localisation"`` (the course's map).
        record: a directory for bags (one per run and per change of roles), or ``None``. A run in which the
            wheelchair never moved is not kept (its bag is deleted when it closes): it shows nothing to learn.
        corrections: a person at the assistant's page corrects the learned assistant ``corrections.model``
            (:mod:`lad.apps.web.corrections`): it records into ``corrections.directory`` (``record`` must be
            ``None`` or that directory), and the assistant's seat keeps that model.
    """

    def __init__(self, triad: Triad, track: tuple[int, ...], *, roles: Roles,
                 models: Mapping[str, object] | None = None, seed: int = 0, map_mode: str = "scan",
                 record: Path | None = None, corrections: CorrectionRecorder | None = None):
        if triad.batch_size != 1:
            raise InputError("Teleop", "triad", triad.batch_size, "a triad of one seat")
        if map_mode not in ("scan", "localisation"):
            raise InputError("lad serve", "map", map_mode, "'scan' or 'localisation'")
        self.triad, self.track, self.seed, self.map_mode = triad, tuple(track), int(seed), map_mode
        self.models = dict(models or {})
        self.corrections = corrections
        if corrections is not None:
            record = corrections.bags_into(record)
        self.roles = self._supervised(roles.check(self.models))
        self.record_dir = None if record is None else Path(record)
        self.driver, self.assistant = _Person(), _Person()
        self.run = 0
        self.bags: list[Path] = []
        self.dropped_bags = 0  # runs not kept because the wheelchair never moved in them
        self.recording_error: str | None = None  # why the recording stopped (a full disk), for the pages
        self._recorder = None
        self._bag_moved = False
        self.tick_times: deque[float] = deque(maxlen=50)
        self.last: Tick | None = None
        self.live = None  # a live view (lad.apps.live.LiveView) given every tick, or None
        self.failsafe: dict[str, bool] = {"driver_stale": False, "assistant_stale": False,
                                          "driver_latched": False, "assistant_latched": False}
        self.new_run()

    def _supervised(self, roles: Roles) -> Roles:
        """``roles``, if they keep the corrected model in the assistant's seat (with ``--corrections``)."""
        if self.corrections is not None and roles.assistant != self.corrections.model:
            raise InputError("lad serve --corrections", "assistant", roles.assistant,
                             f"{self.corrections.model}, the model being corrected (restart lad serve to correct "
                             "another)")
        return roles

    @classmethod
    def build(cls, *, course: str = "test", track: int = 1, wheelchair: str = "arta", roles: Roles | None = None,
              models: Iterable[str] = (), seed: int = 0, map_mode: str = "scan", record: Path | None = None,
              safety: str = "collision_avoidance", arbitration: str = "ask_for_help",
              corrections: CorrectionRecorder | None = None) -> Teleop:
        """A Teleop from names, as ``lad serve`` takes them: a built-in course (or YAML file) and track, a
        wheelchair preset (or spec file), the roles, and ``model:RUN`` learned assistants to offer (loaded
        once here, as ``lad drive --assistant`` loads them); ``corrections``: a person corrects the roles'
        ``model:RUN`` assistant. Compiles and warms up the loop before returning."""
        from lad.apps.drive_cli import resolve_assistant
        from lad.control.arbitration import ArbitrationConfig
        from lad.control.safety import SafetyConfig
        from lad.sim.spec_yaml import get_spec
        from lad.world.catalogue import get_course

        the_course, spec = get_course(course), get_spec(wheelchair)
        if track not in the_course.tracks:
            raise InputError(the_course.name, "track", track, f"one of the course's tracks {sorted(the_course.tracks)}")
        roles = roles or Roles()
        if corrections is not None and roles.assistant != corrections.model:
            raise InputError("lad serve", "--assistant", roles.assistant,
                             "model:RUN with --corrections (the learned assistant a person corrects)")
        names = list(dict.fromkeys([*models, *([roles.assistant] if roles.assistant.startswith("model:") else [])]))
        for name in names:
            if not name.startswith("model:"):
                raise InputError("lad serve", "model", name, "model:RUN (a run directory of lad train)")
        loaded = {name: resolve_assistant(name, the_course, spec)[0] for name in names}
        _, make_remote = resolve_assistant("remote", the_course, spec)
        config = TriadConfig(arbitration=ArbitrationConfig(mode=arbitration), safety=SafetyConfig(mode=safety))
        triad = Triad(the_course, spec, [roles.check(loaded).seat(loaded)], config, make_remote=make_remote)
        warm_up = triad.start_lap(the_course.tracks[track], seed=seed, keep_trace=False)
        for _ in range(2):  # numba's compiled kernels load on the first ticks: before any page connects
            tick = warm_up.step({0: SeatInput(driver=(0.0, 0.0), assistant=(0.0, 0.0))})
        ScanMap.for_course(the_course, free_range=4.0).add(tick.values["pose"][0], tick.values["scan"][0])
        teleop = cls(triad, the_course.tracks[track], roles=roles, models=loaded, seed=seed, map_mode=map_mode,
                     record=record, corrections=corrections)
        return teleop

    # -- runs, roles, recording -----------------------------------------------------------------------
    def new_run(self) -> None:
        """Start again from the track's first goal (a new bag when recording)."""
        self._close_bag()
        self.run += 1
        self.lap = self.triad.start_lap(self.track, seed=self.seed + self.run - 1, endless=True,
                                            keep_trace=False, sink=self._sink)
        self.lap.set_seat(0, self.roles.seat(self.models))
        spec = self.triad.spec
        free_range = min((s.range_max for s in spec.scanners), default=4.0)
        self.scan_map = ScanMap.for_course(self.triad.course, free_range=free_range)
        self._map_sent = -1
        self._open_bag()

    def set_roles(self, roles: Roles) -> None:
        """Change who sits where while driving (a new bag when recording, so each bag has one cast)."""
        roles = self._supervised(roles.check(self.models))
        if roles == self.roles:
            return
        self.roles = roles
        self.lap.set_seat(0, roles.seat(self.models))
        if self._recorder is not None:
            self._close_bag()
            self._open_bag()

    def _open_bag(self) -> None:
        if self.record_dir is None:
            return
        from lad.data.bag_writer import BagRecorder

        self.record_dir.mkdir(parents=True, exist_ok=True)
        k = len(self.bags) + 1
        while (self.record_dir / f"web-{k:03d}").exists():
            k += 1
        path = self.record_dir / f"web-{k:03d}"
        roles = self.roles
        driver = roles.disability if roles.driver == PERSON else roles.driver
        metadata = {"lad.track": " ".join(map(str, self.track)), "lad.driver": driver,
                    "lad.assistant": roles.assistant, "lad.dt": repr(self.lap.dt), "lad.source": "lad serve",
                    "lad.seed": str(self.seed + self.run - 1), "lad.help_policy": roles.help_policy,
                    **{f"lad.role.{k}": v for k, v in roles.as_dict().items()}}
        if self.corrections is not None:
            metadata |= {"lad.round": str(self.corrections.round), "lad.demonstrator": PERSON}
        from lad.data.bag_sink import BagSink

        recorder = BagRecorder(path, spec=self.triad.spec, course=self.triad.course, metadata=metadata,
                               dt=self.lap.dt)
        self.bags.append(path)
        self._bag_moved = False
        try:
            self._recorder = recorder.open()
        except (OSError, LadError) as error:
            self._recording_failed(recorder, error)
            return
        self._bag_sink = BagSink(self._recorder)
        self.recording_error = None
        if self.corrections is not None:
            self.corrections.open_bag(path.name)

    def _recording_failed(self, recorder, error: Exception) -> None:
        """A write failed (a full disk): stop this bag, keep driving, and say so in every message. What was
        flushed stays in the bag for ``lad bag repair``; the next run tries to record again."""
        self._recorder = None
        if self.corrections is not None:
            self.corrections.close_bag(kept=True)  # what was flushed stays, for lad bag repair
        try:
            recorder.close(complete=False)
        except (OSError, LadError):
            pass  # the disk is still full: the bag stays as it was flushed
        reason = error.strerror if isinstance(error, OSError) and error.strerror else str(error)
        self.recording_error = f"recording stopped: {recorder.path}: {reason}"
        log.error("%s; the drive goes on unrecorded (free some space: the next run records again; "
                  "`lad bag repair %s` recovers what was flushed)", self.recording_error, recorder.path)

    def _close_bag(self) -> None:
        if self._recorder is not None:
            recorder, self._recorder = self._recorder, None
            if self.corrections is not None:
                self.corrections.close_bag(kept=self._bag_moved)
            try:
                recorder.close()
            except (OSError, LadError) as error:
                self._recording_failed(recorder, error)
                return
            if not self._bag_moved:  # an empty run: nothing to learn from, and it would stop a dataset build
                import shutil

                shutil.rmtree(recorder.path, ignore_errors=True)
                self.bags.remove(recorder.path)
                self.dropped_bags += 1

    def _sink(self, tick: Tick) -> None:
        if self._recorder is not None:
            try:
                self._bag_sink(tick)
            except (OSError, LadError) as error:
                self._recording_failed(self._recorder, error)
                return
            v = tick.values
            if v["active"][0] and (np.any(v["command"][0] != 0) or np.any(v["velocity"][0] != 0)):
                self._bag_moved = True

    def close(self) -> None:
        """Finish the recording."""
        self._close_bag()

    @property
    def recording(self) -> str | None:
        """The name of the bag being written (not its path: pages without the token see it), if any."""
        return self.bags[-1].name if self._recorder is not None else None

    # -- people ---------------------------------------------------------------------------------------
    def claim(self, seat: str, connection: int) -> None:
        """Connection ``connection`` now holds ``seat`` (``"driver"`` or ``"assistant"``); earlier pages' inputs
        stop counting."""
        person = self._person(seat)
        person.owner = connection
        person.link.forget()
        person.latched = True

    def release(self, seat: str, connection: int) -> None:
        """Connection ``connection`` left; if it held ``seat``, nothing it sent counts any more."""
        person = self._person(seat)
        if person.owner == connection:
            person.owner = None
            person.link.forget()

    def stale_at(self, seat: str) -> float | None:
        """[s] when the seat's newest input stops counting (``None``: no input counts, or nobody sits there),
        so that the server can stop the wheelchair at that moment rather than at the next tick."""
        if not self._seated(seat):
            return None
        return self._person(seat).link.deadline()

    def _seated(self, seat: str) -> bool:
        """Whether a person's page acts in ``seat``: it is the person's, or the person oversees the model there."""
        return getattr(self.roles, seat) == PERSON or (seat == "assistant" and self.corrections is not None)

    def _person(self, seat: str) -> _Person:
        if seat not in ("driver", "assistant"):
            raise InputError("Teleop", "seat", seat, "'driver' or 'assistant'")
        return self.driver if seat == "driver" else self.assistant

    def driver_input(self, message: InputMessage, now: float, connection: int | None = None) -> bool:
        """A driver page's input at ``now`` [s]; returns whether it counts (the seat's page, not too old)."""
        return self._input(self.driver, message, now, connection)

    def assistant_input(self, message: InputMessage, now: float, connection: int | None = None) -> bool:
        """An assistant page's input at ``now`` [s]; returns whether it counts."""
        return self._input(self.assistant, message, now, connection)

    @staticmethod
    def _input(person: _Person, message: InputMessage, now: float, connection: int | None) -> bool:
        if connection is not None and person.owner != connection:
            return False
        if not person.link.received(message.seen_tick, now):
            return False
        if person.latched and stick_neutral(message.stick):
            person.latched = False
        person.stick = (0.0, 0.0) if person.latched else message.stick
        if message.help is not None:
            person.help = message.help
        if message.assistance is not None:
            person.assistance = message.assistance
        if message.takeover is not None:
            person.takeover = message.takeover
        return True

    def seat_input(self, now: float) -> SeatInput | None:
        """What the people do this tick, with the failsafes: a stale driver stops the wheelchair; a stale
        assistant loses their say and the driver keeps control."""
        roles, d, a = self.roles, self.driver, self.assistant
        driver_stale = roles.driver == PERSON and not d.link.fresh(now)
        assistant_stale = self._seated("assistant") and not a.link.fresh(now)
        for person, stale in ((d, driver_stale), (a, assistant_stale)):
            if stale:
                person.latched, person.stick = True, (0.0, 0.0)
        self.failsafe = {"driver_stale": driver_stale, "assistant_stale": assistant_stale,
                         "driver_latched": roles.driver == PERSON and d.latched,
                         "assistant_latched": self._seated("assistant") and a.latched}
        parts: dict = {}
        if roles.driver == PERSON:
            if driver_stale:
                parts.update(driver=(0.0, 0.0), help=False, stop=True)
            else:
                parts.update(driver=d.stick, help=d.help)
        assistance = d.assistance if roles.driver == PERSON else True
        if roles.assistant == PERSON:
            if assistant_stale:
                assistance = False
            else:
                parts.update(assistant=a.stick, takeover=a.takeover)
        elif self.corrections is not None:
            # The model assists; a person who engages leads (a stale page has no say: the model goes on).
            engaged = not assistant_stale and (a.takeover or not stick_neutral(a.stick))
            if self.corrections.lead(engaged):
                parts.update(assistant=a.stick, takeover=True)
        if not assistance:
            parts["assistance"] = False
        return SeatInput(**parts) if parts else None

    # -- ticks ----------------------------------------------------------------------------------------
    def tick(self, now: float) -> Tick:
        """One tick of the drive at wall-clock ``now`` [s]."""
        seat = self.seat_input(now)
        tick = self.lap.step({0: seat} if seat is not None else None)
        v = tick.values
        if self.corrections is not None:
            self.corrections.ticked(tick.time, bool(np.any(v["command"][0] != 0) or np.any(v["velocity"][0] != 0)))
        if self.map_mode == "scan":
            self.scan_map.add(v["pose"][0], v["scan"][0])
        self.last = tick
        self.tick_times.append(now)
        if self.live is not None:
            self.live(tick)
        return tick

    def sent(self, tick: Tick, now: float) -> None:
        """The tick's messages went out at ``now`` [s] (the links' clocks start from here)."""
        self.driver.link.sent(tick.index, now)
        self.assistant.link.sent(tick.index, now)

    def tick_rate(self) -> float:
        """[Hz] ticks per second over the last few seconds of wall-clock time."""
        times = self.tick_times
        if len(times) < 2:
            return 0.0
        return (len(times) - 1) / (times[-1] - times[0])

    # -- messages -------------------------------------------------------------------------------------
    def choices(self) -> dict:
        """The names the role menus offer."""
        files = [name for name in (self.roles.driver, self.roles.disability) if is_disability_file(name)]
        return {"drivers": [PERSON, OPTIMAL, *list_disabilities(), *files],
                "disabilities": [OPTIMAL, *list_disabilities(), *files],
                "assistants": ([self.corrections.model] if self.corrections is not None
                               else [PERSON, *BUILT_IN_ASSISTANTS, *self.models]),
                "help_policies": POLICIES.names()}

    def hello(self, role: str) -> str:
        """The first message of a page: the course's frame, the wheelchair, the roles; the driver also gets the
        course itself (a driver sees the world), the assistant only what the robot senses."""
        course, spec, grid = self.triad.course, self.triad.spec, self.triad.course.grid
        h, w = grid.occupancy.shape
        message = {"type": "hello", "role": role, "course": course.name, "wheelchair": spec.name,
                   "dt": self.lap.dt, "extent": [grid.origin.x, grid.origin.y, w * grid.resolution,
                                                     h * grid.resolution],
                   "footprint": [_floats(p) for p in spec.footprint], "roles": self.roles.as_dict(),
                   "choices": self.choices(), "map_mode": self.map_mode, "recording": self.recording,
                   "recording_error": self.public_recording_error(),
                   "range_max": float(max((s.range_max for s in spec.scanners), default=10.0)),
                   "corrections": None if self.corrections is None else {"round": self.corrections.round,
                                                                         "model": self.corrections.model}}
        if role == "driver":
            message["segments"] = [_floats(s, 3) for s in course.segments]
            message["goals"] = {str(g): _floats(p.as_array()) for g, p in course.goals.items()}
            message["track"] = list(self.track)
        return json.dumps(message)

    def map_message(self, *, force: bool = False) -> str | None:
        """The assistant's map as a PNG, when it changed since last sent (or ``force``)."""
        grid = self.triad.course.grid
        if self.map_mode == "localisation":
            if self._map_sent >= 0 and not force:
                return None
            grey = occupancy_grey(grid.occupancy)
            self._map_sent = 0
        else:
            if self.scan_map.version == self._map_sent and not force:
                return None
            grey = self.scan_map.grey()
            self._map_sent = self.scan_map.version
        h, w = grey.shape
        return json.dumps({"type": "map", "mode": self.map_mode, "png": base64.b64encode(grey_png(grey)).decode(),
                           "origin": [grid.origin.x, grid.origin.y], "resolution": grid.resolution,
                           "size": [w, h]})

    def tick_messages(self, tick: Tick) -> dict[str, str]:
        """The tick for each kind of page: ``"assistant"`` (also the viewers': what the robot senses and both
        sticks) and ``"driver"`` (that, plus the goal)."""
        v = tick.values
        common = {"type": "tick", "tick": tick.index, "time": round(tick.time, 3), "pose": _floats(v["pose"][0]),
                  "velocity": _floats(v["velocity"][0]), "scan": scan_base64(v["scan"][0]),
                  "driver_stick": _floats(v["executed"][0]), "intended": _floats(v["intended"][0]),
                  "assistant": round(float(v["assistant"][0, 0]), 4), "help": bool(v["help"][0]),
                  "arbitrated": _floats(v["arbitrated"][0]), "command": _floats(v["command"][0]),
                  "steering": int(v["steering"][0]), "gaze": round(float(v["gaze"][0]), 4),
                  "contact": bool(v["contact"][0]), "intervention": bool(v["intervention"][0]),
                  "failsafe": self.failsafe, "roles": self.roles.as_dict(), "recording": self.recording,
                  "takeover": bool((self.roles.assistant == PERSON and self.assistant.takeover
                                    and not self.failsafe["assistant_stale"])
                                   or (self.corrections is not None and self.corrections.leading)),
                  "assistance": bool(self.driver.assistance), "rate": round(self.tick_rate(), 2),
                  "recording_error": self.public_recording_error()}
        if self.corrections is not None:
            common["supervision"] = self.corrections.status()
        driver = dict(common, goal=int(v["goal"][0]), reached=[g for _, g in tick.reached])
        return {"assistant": json.dumps(common), "driver": json.dumps(driver)}

    def public_recording_error(self) -> str | None:
        """Why the recording stopped, without the bag's directory (pages without the token see it)."""
        if self.recording_error is None:
            return None
        return self.recording_error.replace(f"{self.record_dir}/", "") if self.record_dir else self.recording_error

    def roles_from(self, message: Mapping) -> Roles:
        """Roles from a page's ``{"type": "roles", ...}`` message (missing names keep their current value)."""
        fields = {k: message[k] for k in ("driver", "disability", "assistant", "help_policy") if k in message}
        for k, value in fields.items():
            if not isinstance(value, str) or len(value) > 200:
                raise InputError("roles", k, value, "a name")
        return replace(self.roles, **fields).check(self.models)

