"""The loop of the triadic interaction, one 0.1 s tick at a time (thesis §5.1.1, §4.1.3):

1. **observe** — the simulator's sensing (scan, odometry, bumper; localisation on the map);
2. **act** — the optimal driver's intended command; the disability turns it into the executed stick; the
   assistant gives its command; the help policy decides the help button; the gaze moves;
3. **arbitrate** — ask-for-help (or takeover, or blending) combines driver and assistant;
4. **safety** — the safety layer bends or slows the command against the scan;
5. **step** — the simulator advances the wheelchairs;
6. **instructor** — a wheelchair stuck for too long is moved past the obstacle;

and the lap's bookkeeping: the next goal of the track when the current one is reached. B wheelchairs, each
with its own driver, assistant and help policy (a :class:`Seat`), drive the same track of one course in one
batched run; every tick goes into the :class:`~lad.triad.trace.Trace`.

:meth:`Triad.run_lap` drives a whole lap; :meth:`Triad.start_lap` returns the
:class:`~lad.triad.session.TriadSession` that ``run_lap`` steps, for callers that drive tick by tick — with
people in the seats (:class:`~lad.triad.session.SeatInput`), seats that change while driving, endless drives
and a per-tick sink (``lad serve``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from lad.agents.assistant import Assistant
from lad.agents.disabilities import get_disability
from lad.agents.disability import Disability
from lad.agents.gaze import GazeConfig
from lad.agents.help_policy import HelpPolicy
from lad.agents.instructor import InstructorConfig
from lad.agents.optimal_driver import OptimalDriver, OptimalDriverConfig
from lad.control.arbitration import ArbitrationConfig
from lad.control.dwa import DriveLimits
from lad.control.safety import SafetyConfig, SafetyFilter
from lad.core.errors import ConfigError, InputError
from lad.core.rng import SeedLike
from lad.sim.simulator import SimConfig
from lad.sim.spec import WheelchairSpec
from lad.triad.session import OPTIMAL, SeatInput, Tick, TriadSession, assistant_groups, make_assistant
from lad.triad.trace import Trace
from lad.world.course import Course
from lad.world.reachability import ConfigurationSpace

__all__ = ["OPTIMAL", "Seat", "SeatInput", "Tick", "Triad", "TriadConfig", "TriadSession"]


@dataclass(frozen=True, kw_only=True)
class Seat:
    """Who sits in one wheelchair of the batch: the driver, the assistant and when help is asked for.

    Args:
        driver: ``"optimal"`` or a disability's name (``lad disability list``).
        assistant: ``"none"``, ``"simulated"``, ``"remote"``, or an :class:`~lad.agents.assistant.Assistant`.
        help_policy: when the driver holds the help button.
    """

    driver: str = OPTIMAL
    assistant: str | Assistant = "none"
    help_policy: HelpPolicy = field(default_factory=lambda: HelpPolicy(kind="never"))

    @property
    def assistant_name(self) -> str:
        """The assistant's name for traces and tables."""
        return self.assistant if isinstance(self.assistant, str) else getattr(self.assistant, "name", "model")


@dataclass(frozen=True, kw_only=True)
class TriadConfig:
    """Everything about the interaction except who sits where."""

    sim: SimConfig = field(default_factory=SimConfig)
    driver: OptimalDriverConfig = field(default_factory=OptimalDriverConfig)
    arbitration: ArbitrationConfig = field(default_factory=ArbitrationConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    instructor: InstructorConfig = field(default_factory=InstructorConfig)
    gaze: GazeConfig = field(default_factory=GazeConfig)
    max_lap_time: float = 600.0  # [s] a lap not finished by then is cut off (its lap time is nan)
    record_scans: bool = True  # keep every scan in the trace (the largest part of it)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.max_lap_time) and self.max_lap_time > 0):
            raise ConfigError("TriadConfig", "max_lap_time", self.max_lap_time, "a positive time [s]")


class Triad:
    """B wheelchairs of one model on one course, each with its own :class:`Seat`.

    Args:
        course: the course.
        spec: the wheelchair model.
        seats: one per wheelchair.
        config: the interaction's settings.
        make_remote: builds a remote assistant for seats that ask for one (see ``lad.agents.remote_assistant``).
        disabilities: disabilities by the drivers' names, used instead of the catalogue's for seats naming them
            (e.g. a candidate scale of ``lad disability calibrate``).

    Example:
        >>> from lad.world.catalogue import get_course
        >>> from lad.sim.spec_yaml import get_spec
        >>> triad = Triad(get_course("test"), get_spec("arta"), [Seat(driver="driver-3", assistant="simulated",
        ...               help_policy=HelpPolicy(kind="always"))])
        >>> trace = triad.run_lap((1, 2), seed=0)  # doctest: +SKIP
    """

    def __init__(self, course: Course, spec: WheelchairSpec, seats: Sequence[Seat],
                 config: TriadConfig | None = None, *, make_remote: Callable[[], Assistant] | None = None,
                 disabilities: Mapping[str, Disability] | None = None):
        if not seats:
            raise InputError("Triad", "seats", seats, "at least one Seat")
        self.course, self.spec, self.seats = course, spec, tuple(seats)
        self.config = config or TriadConfig()
        self.limits = DriveLimits.from_spec(spec)
        self.driver = OptimalDriver(course, self.limits, self.config.driver)
        self.driver.planner.precompute(np.array([g.as_array() for g in course.goals.values()]))
        self.space = ConfigurationSpace.build(course.grid, spec.footprint)
        scan_angles = 2 * np.pi * np.arange(720) / 720  # the merged scan's channels in base_link
        self.safety = SafetyFilter(spec.footprint, scan_angles, self.limits.as_array(), self.config.safety,
                                   scanners=spec.scanners)
        given = dict(disabilities or {})
        self.disabilities = {s.driver: given[s.driver] if s.driver in given else get_disability(s.driver)
                             for s in self.seats if s.driver != OPTIMAL}
        # One assistant per kind, serving all the seats that name it (a remote assistant keeps one belief per
        # wheelchair); an Assistant object given in a seat serves that seat.
        self.make_remote = make_remote
        # (assistant, members (B,) bool) per kind, and the kinds' keys (see lad.triad.session.assistant_groups)
        self.assistant_groups, self.assistant_keys = assistant_groups(
            self.seats, {}, lambda seat: make_assistant(seat, make_remote))
        self.assistants = [helper for helper, _ in self.assistant_groups]

    @property
    def batch_size(self) -> int:
        """B."""
        return len(self.seats)

    def start_lap(self, track: Sequence[int], *, seed: SeedLike, endless: bool = False,
                  progress: Callable[[int, int], None] | None = None, sink: Callable[[Tick], None] | None = None,
                  keep_trace: bool = True) -> TriadSession:
        """A lap of ``track`` to drive one tick at a time (:meth:`TriadSession.step`), people in seats or not.

        Args:
            track: goal ids; the lap starts at the first goal's pose and ends on reaching the last.
            seed: the run's seed (the same seed and inputs give the same ticks, bit for bit).
            endless: after the track's last goal, drive on to random goals of the course, without time limit.
            progress: called as ``progress(goals_reached, goals_total)`` when a wheelchair reaches a goal.
            sink: called with every :class:`~lad.triad.session.Tick` (e.g. to stream a bag).
            keep_trace: keep every tick for :meth:`TriadSession.trace` (an endless drive may not want to).
        """
        return TriadSession(self, track, seed=seed, endless=endless, progress=progress, sink=sink,
                            keep_trace=keep_trace)

    def run_lap(self, track: Sequence[int], *, seed: SeedLike, progress: Callable[[int, int], None] | None = None
                ) -> Trace:
        """Every wheelchair drives ``track`` (goal ids) once from its first goal; returns the trace.

        Args:
            track: goal ids; the lap starts at the first goal's pose and ends on reaching the last.
            seed: the run's seed (the same seed gives the same trace, bit for bit).
            progress: called as ``progress(goals_reached, goals_total)`` when a wheelchair reaches a goal.
        """
        session = self.start_lap(track, seed=seed, progress=progress)
        done = session.done
        while not done:
            done = session.step().done  # (the tick's own copy of session.done: one property call less a tick)
        return session.trace()
