"""The triadic interaction of B wheelchairs on one course (thesis §5.1.1, §4.1.3).

A :class:`Triad` is B wheelchairs of one model on one course, each with its own driver, assistant and help
policy (a :class:`Seat`), driving the same track in one batched run; every tick goes into the
:class:`~lad.triad.trace.Trace`. It builds the laps' shared :class:`~lad.triad.setup.TriadSetup` once; each lap
is a :class:`~lad.triad.state.LapState` stepped by :func:`lad.triad.stages.step` (observe, drive, impair,
assist, arbitrate, filter, look, advance, instruct).

:meth:`Triad.run_lap` drives a whole lap; :meth:`Triad.start_lap` returns the
:class:`~lad.triad.lap.TriadLap` that ``run_lap`` steps, for callers that drive tick by tick — with
people in the seats (:class:`~lad.triad.lap.SeatInput`), seats that change while driving, endless drives
and a per-tick sink (``lad serve``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

from lad.agents.assistant import Assistant
from lad.agents.disabilities import get_disability
from lad.agents.disability import Disability
from lad.control.dwa import DriveLimits
from lad.control.safety import SafetyFilter
from lad.core.errors import InputError
from lad.core.rng import SeedLike
from lad.sim.spec import WheelchairSpec
from lad.triad.lap import SeatInput, Tick, TriadLap
from lad.triad.seats import OPTIMAL, Seat, assistant_groups, make_assistant
from lad.triad.setup import TriadConfig, TriadSetup
from lad.triad.trace import Trace
from lad.world.course import Course
from lad.world.reachability import ConfigurationSpace

__all__ = ["OPTIMAL", "Seat", "SeatInput", "Tick", "Triad", "TriadConfig", "TriadLap"]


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
        >>> from lad.agents.help_policy import HelpPolicy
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
        # What every lap shares: the course, the chair, the settings, the planner's cache, the safety geometry.
        self.setup = TriadSetup.build(course, spec, self.config, disabilities=disabilities, make_remote=make_remote)
        given = dict(disabilities or {})
        self.disabilities = {s.driver: given[s.driver] if s.driver in given else get_disability(s.driver)
                             for s in self.seats if s.driver != OPTIMAL}
        # One assistant per kind, serving all the seats that name it (a remote assistant keeps one belief per
        # wheelchair); an Assistant object given in a seat serves that seat.
        self.make_remote = make_remote
        # (assistant, members (B,) bool) per kind, and the kinds' keys (see lad.triad.seats.assistant_groups)
        self.assistant_groups, self.assistant_keys = assistant_groups(
            self.seats, {}, lambda seat: make_assistant(seat, make_remote))
        self.assistants = [helper for helper, _ in self.assistant_groups]

    @property
    def batch_size(self) -> int:
        """B."""
        return len(self.seats)

    @property
    def limits(self) -> DriveLimits:
        """The wheelchair's drive limits."""
        return self.setup.limits

    @property
    def space(self) -> ConfigurationSpace:
        """The course's configuration space for the footprint."""
        return self.setup.space

    @property
    def safety(self) -> SafetyFilter:
        """The safety layer."""
        return self.setup.safety

    def start_lap(self, track: Sequence[int], *, seed: SeedLike, endless: bool = False,
                  progress: Callable[[int, int], None] | None = None, sink: Callable[[Tick], None] | None = None,
                  keep_trace: bool = True) -> TriadLap:
        """A lap of ``track`` to drive one tick at a time (:meth:`TriadLap.step`), people in seats or not.

        Args:
            track: goal ids; the lap starts at the first goal's pose and ends on reaching the last.
            seed: the run's seed (the same seed and inputs give the same ticks, bit for bit).
            endless: after the track's last goal, drive on to random goals of the course, without time limit.
            progress: called as ``progress(goals_reached, goals_total)`` when a wheelchair reaches a goal.
            sink: called with every :class:`~lad.triad.stages.Tick` (e.g. to stream a bag).
            keep_trace: keep every tick for :meth:`TriadLap.trace` (an endless drive may not want to).
        """
        return TriadLap(self, track, seed=seed, endless=endless, progress=progress, sink=sink,
                            keep_trace=keep_trace)

    def run_lap(self, track: Sequence[int], *, seed: SeedLike, progress: Callable[[int, int], None] | None = None
                ) -> Trace:
        """Every wheelchair drives ``track`` (goal ids) once from its first goal; returns the trace.

        Args:
            track: goal ids; the lap starts at the first goal's pose and ends on reaching the last.
            seed: the run's seed (the same seed gives the same trace, bit for bit).
            progress: called as ``progress(goals_reached, goals_total)`` when a wheelchair reaches a goal.
        """
        lap = self.start_lap(track, seed=seed, progress=progress)
        done = lap.done
        while not done:
            done = lap.step().done
        return lap.trace()
