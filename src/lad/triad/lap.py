"""A lap of the triadic interaction one tick at a time, with people in the seats (thesis §§ 3.1–3.3, 5.1.1).

:meth:`lad.triad.loop.Triad.start_lap` makes a :class:`TriadLap`: a thin holder of the triad's
:class:`~lad.triad.setup.TriadSetup` and the lap's :class:`~lad.triad.state.LapState`. Each
:meth:`~TriadLap.step` turns what people do into :class:`~lad.agents.observation.Hands`, calls
:func:`lad.triad.stages.step` and keeps the new state, records the :class:`~lad.triad.stages.Tick` into the
trace and hands it to the ``sink``. ``Triad.run_lap`` is a loop over ``step()`` and nothing else, so a lap
without people gives the same trace, bit for bit.

People take part through a :class:`SeatInput` per seat and tick:

- ``driver``: a person's stick replaces the optimal driver's *intended* command; the seat's disability still
  acts on it, as the thesis imposed a simulated impairment on a real joystick. The optimal driver keeps
  planning to the goal, so the simulated assistant (which follows the plan) still knows where to go;
- ``assistant``: a person's stick replaces the assistant's command (the seat's assistant is still asked, so
  its memory stays current);
- ``help``: the help button, instead of the seat's help policy;
- ``takeover``: the assistant takes over both axes (help is recorded as on);
- ``assistance``: ``False`` switches assistance off for the tick (help and takeover ignored: the driver
  drives alone);
- ``stop``: the wheelchair is commanded to rest (the web app's failsafe for a stale driver).

The person policies of :mod:`lad.agents.person` read these; the instructor watches simulated drivers only (a
person standing still may mean to).

Who sits in a seat can change between ticks (:meth:`TriadLap.set_seat`), and an *endless* lap draws a
random next goal whenever one is reached (free driving). A ``sink`` is called with every :class:`Tick`
(e.g. to stream a bag while driving).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lad.agents.observation import NOBODY, Hands
from lad.core.errors import ConfigError, InputError
from lad.core.rng import SeedLike
from lad.sim.simulator import SimObservation
from lad.triad.seats import (
    OPTIMAL,
    Seat,
    SeatedAssistants,
    assistant_groups,
    group_seats,
    make_assistant,
    with_disabilities,
)
from lad.triad.stages import Tick, step
from lad.triad.state import LapState, goal_pose, start_lap_state
from lad.triad.trace import Trace, TraceRecorder

if TYPE_CHECKING:
    from lad.triad.loop import Triad

__all__ = ["OPTIMAL", "SeatInput", "Tick", "TriadLap", "hands_of"]


def _stick(name: str, value) -> np.ndarray | None:
    if value is None:
        return None
    stick = np.asarray(value, dtype=np.float64).reshape(-1)
    if stick.shape != (2,) or not np.isfinite(stick).all() or np.abs(stick).max() > 1.0:
        raise ConfigError("SeatInput", name, value, "a finite [linear, angular] stick in [-1, 1]")
    return stick


@dataclass(frozen=True, kw_only=True)
class SeatInput:
    """What people do in one seat during one tick; ``None`` leaves that part to the simulated agent.

    Args:
        driver: ``(2,)`` [-1, 1] a person's ``[linear, angular]`` stick, before the seat's disability.
        assistant: ``(2,)`` [-1, 1] a person's assistant stick (ask-for-help uses its angular axis only).
        help: the help button (instead of the seat's help policy).
        takeover: the assistant takes over both axes.
        assistance: ``False``: no assistance this tick, whatever the help button and takeover say.
        stop: command the wheelchair to rest (after the safety layer).
    """

    driver: np.ndarray | None = None
    assistant: np.ndarray | None = None
    help: bool | None = None
    takeover: bool = False
    assistance: bool = True
    stop: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "driver", _stick("driver", self.driver))
        object.__setattr__(self, "assistant", _stick("assistant", self.assistant))


def hands_of(inputs: Mapping[int, SeatInput], n: int) -> Hands:
    """The :class:`~lad.agents.observation.Hands` of a batch of ``n`` seats from each seat's input."""
    driver, assistant, helped, takeover, off, stop = (np.zeros(n, dtype=bool) for _ in range(6))
    driver_sticks, assistant_sticks, pressed = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n, dtype=bool)
    for b, seat in inputs.items():
        if not 0 <= b < n:
            raise InputError("TriadLap.step", "inputs", b, f"wheelchair indices 0 <= b < {n}")
        if seat.driver is not None:
            driver[b], driver_sticks[b] = True, seat.driver
        if seat.assistant is not None:
            assistant[b], assistant_sticks[b] = True, seat.assistant
        if seat.help is not None:
            helped[b], pressed[b] = True, bool(seat.help)
        off[b] = not seat.assistance
        takeover[b] = seat.takeover and seat.assistance
        stop[b] = seat.stop

    def some(mask: np.ndarray) -> np.ndarray | None:
        return mask if mask.any() else None

    return Hands(driver=some(driver), driver_stick=driver_sticks, assistant=some(assistant),
                 assistant_stick=assistant_sticks, help=some(helped), help_pressed=pressed, takeover=some(takeover),
                 off=some(off), stop=some(stop))


class TriadLap:
    """One lap (or an endless drive) of a :class:`~lad.triad.loop.Triad`, stepped by the caller.

    Made by :meth:`lad.triad.loop.Triad.start_lap`. The triad's assistants serve its laps (a remote
    assistant's belief, a learned model's window), so one lap of a triad runs at a time; the lap's other
    state is its own (:attr:`state`).

    Example:
        >>> lap = triad.start_lap((1, 2), seed=0)  # doctest: +SKIP
        >>> while not lap.done:  # doctest: +SKIP
        ...     tick = lap.step({0: SeatInput(driver=[0.5, 0.0])})
        >>> trace = lap.trace()  # doctest: +SKIP
    """

    def __init__(self, triad: Triad, track, *, seed: SeedLike, endless: bool = False,
                 progress: Callable[[int, int], None] | None = None, sink: Callable[[Tick], None] | None = None,
                 keep_trace: bool = True):
        self.triad, self.setup = triad, triad.setup
        seats = group_seats(triad.seats, triad.disabilities,
                            SeatedAssistants(triad.assistant_groups, triad.assistant_keys))
        self.state: LapState = start_lap_state(self.setup, seats, track, seed=seed, endless=endless)
        self.progress, self.sink = progress, sink
        n, max_ticks = self.batch_size, self.state.progress.max_ticks
        capacity = 4096 if max_ticks is None else min(max_ticks + 1, max(64, 65536 // n))
        self._recorder = (TraceRecorder(n, record_scans=triad.config.record_scans, capacity=capacity)
                          if keep_trace else None)

    # -- state ------------------------------------------------------------------------------------------
    @property
    def batch_size(self) -> int:
        """B."""
        return self.state.batch_size

    @property
    def dt(self) -> float:
        """[s] the tick."""
        return self.setup.dt

    @property
    def track(self) -> tuple[int, ...]:
        """The lap's goal ids."""
        return self.state.progress.track

    @property
    def seats(self) -> tuple[Seat, ...]:
        """Who sits in each wheelchair."""
        return self.state.seats.seats

    @property
    def obs(self) -> SimObservation:
        """The latest sensing (what the next tick observes)."""
        return self.state.sensed

    @property
    def n_ticks(self) -> int:
        """Ticks done."""
        return self.state.progress.ticks

    @property
    def done(self) -> bool:
        """The lap is over: every wheelchair finished its track, or the lap's time ran out (never if endless)."""
        return self.state.progress.done

    @property
    def goals(self) -> np.ndarray:
        """``(B,)`` the goal id each wheelchair drives to (0 once its lap is over)."""
        progress = self.state.progress
        return np.where(progress.active, progress.goal, 0)

    # -- changes between ticks ---------------------------------------------------------------------------
    def set_goal(self, b: int, goal: int) -> None:
        """Wheelchair ``b`` drives to goal id ``goal`` from now on (its lap keeps running)."""
        course = self.setup.course
        if goal not in course.goals:
            raise InputError(course.name, "goal", goal, f"goal ids {sorted(course.goals)}")
        progress = self.state.progress
        goals, active = progress.goal.copy(), progress.active.copy()
        goals[b], active[b] = int(goal), True
        self.state = self.state._replace(progress=progress._replace(goal=goals, active=active))
        self.state.driver.set_goal(int(b), goal_pose(self.setup, goal))

    def set_seat(self, b: int, seat: Seat) -> None:
        """Who sits in wheelchair ``b`` from the next tick on: its driver (disability), assistant, help policy.

        A disability or assistant new to the lap starts fresh (its state drawn from the lap's event
        stream); one already serving another seat, or this seat before, keeps its state.
        """
        if not 0 <= b < self.batch_size:
            raise InputError("TriadLap", "wheelchair", b, f"0 <= b < {self.batch_size}")
        state, n = self.state, self.batch_size
        event = state.streams.event
        seats = list(state.seats.seats)
        seats[b] = seat
        disabilities = with_disabilities(seats, state.seats.disabilities)
        impairments = dict(state.impairments)
        for name, disability in disabilities.items():
            if name not in impairments:
                impairments[name] = disability.initial_state(n, event)

        def fresh(new: Seat):
            helper = make_assistant(new, self.setup.make_remote)
            helper.reset(n, event)
            return helper

        groups, keys = assistant_groups(seats, state.seats.assistants.known, fresh)
        self.state = state._replace(seats=group_seats(seats, disabilities, SeatedAssistants(groups, keys)),
                                    impairments=impairments)

    # -- one tick ---------------------------------------------------------------------------------------
    def step(self, inputs: Mapping[int, SeatInput] | None = None) -> Tick:
        """Advance one tick (``dt`` of simulated time); ``inputs`` maps wheelchair index to what people do."""
        if self.done:
            raise InputError("TriadLap", "step", self.n_ticks, "a lap that is not over (lap.done is False)")
        before = self.state.progress.reached
        self.state, tick = step(self.setup, self.state, hands_of(inputs, self.batch_size) if inputs else NOBODY)
        if self._recorder is not None:
            for b, goal, path in tick.plans:
                self._recorder.add_plan(b, goal, path)
            self._recorder.record_values(tick.time, tick.values)
        if self.progress is not None:
            total = self.batch_size * (len(self.track) - 1)
            for k in range(len(tick.reached)):
                self.progress(before + k + 1, total)
        if self.sink is not None:
            self.sink(tick)
        return tick

    # -- the record -------------------------------------------------------------------------------------
    def trace(self) -> Trace:
        """The trace of every tick so far (a lap started with ``keep_trace=False`` has none)."""
        if self._recorder is None:
            raise InputError("TriadLap", "keep_trace", False, "a lap started with keep_trace=True")
        return self._recorder.finish(dt=self.dt, course=self.setup.course.name, track=self.track,
                                     drivers=tuple(s.driver for s in self.seats),
                                     assistants=tuple(s.assistant_name for s in self.seats),
                                     finish_time=self.state.progress.finish)
