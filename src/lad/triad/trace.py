"""The per-tick trace: the one record of a run that metrics, plots, bags and datasets read.

A run drives B wheelchairs at once; every field is an array over ticks and wheelchairs, ``(T, B, ...)``.
Commands are kept in both units where it matters: the sticks in normalised joystick units, the command sent to
the wheelchair (after arbitration and the safety layer) in m/s and rad/s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

#: Per-tick fields, their dtype and the shape of one wheelchair's value.
TICK_FIELDS: dict[str, tuple[type, tuple[int, ...]]] = {
    "pose": (np.float64, (3,)),  # [m, m, rad] base_link in the map frame, before the tick's motion
    "velocity": (np.float64, (2,)),  # [m/s, rad/s] odometry
    "scan": (np.float32, (720,)),  # [m] merged scan (REP 117 inf/nan)
    "intended": (np.float64, (2,)),  # [-1, 1] the driver's intended stick (the optimal command)
    "executed": (np.float64, (2,)),  # [-1, 1] the driver's stick after the disability
    "assistant": (np.float64, (1,)),  # [-1, 1] the assistant's angular stick
    "help": (np.bool_, ()),  # the help button
    "arbitrated": (np.float64, (2,)),  # [-1, 1] stick after arbitration
    "command": (np.float64, (2,)),  # [m/s, rad/s] sent to the wheelchair, after the safety layer
    "steering": (np.int8, ()),  # who steered: lad.control.arbitration.Steering codes
    "gaze": (np.float64, ()),  # [rad] the driver's gaze yaw in base_link
    "goal": (np.int32, ()),  # the goal id being driven to (0 once the lap is over)
    "plan_distance": (np.float64, ()),  # [m] from the current planned path
    "escape": (np.bool_, ()),  # an escape (back-up) sequence is running
    "contact": (np.bool_, ()),  # stopped at an obstacle during the previous tick
    "intervention": (np.bool_, ()),  # the instructor moved the wheelchair at this tick
    "active": (np.bool_, ()),  # the lap is still running
}


@dataclass(frozen=True)
class Plan:
    """A planned path, as made at one tick for one wheelchair."""

    tick: int
    wheelchair: int
    goal: int
    path: np.ndarray  # (K, 2) [m] map frame


@dataclass(frozen=True, eq=False)
class Trace:
    """Every tick of a run of B wheelchairs on one course and track.

    Attributes beyond the per-tick arrays: ``dt`` [s], the course and track, per-wheelchair labels (driver,
    assistant), the finishing time of each lap (``nan`` if it timed out), and every plan made.
    """

    dt: float  # [s]
    course: str
    track: tuple[int, ...]
    drivers: tuple[str, ...]  # (B,) driver name per wheelchair (e.g. "optimal", "driver-3")
    assistants: tuple[str, ...]  # (B,)
    time: np.ndarray  # (T,) [s]
    arrays: dict[str, np.ndarray]  # name -> (T, B, ...)
    finish_time: np.ndarray  # (B,) [s], nan where the lap did not finish
    plans: tuple[Plan, ...] = field(default=())

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = object.__getattribute__(self, "arrays")
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def n_ticks(self) -> int:
        """T."""
        return len(self.time)

    @property
    def batch_size(self) -> int:
        """B."""
        return len(self.drivers)

    def lap_ticks(self, b: int) -> np.ndarray:
        """Boolean ``(T,)``: the ticks during which wheelchair ``b``'s lap was running."""
        return self.arrays["active"][:, b]

    def save(self, path: str | Path) -> Path:
        """Write the trace to one compressed ``.npz`` file (plans included)."""
        path = Path(path)
        meta = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("arrays", "plans", "time",
                                                                                      "finish_time")}
        plan_index = np.array([[p.tick, p.wheelchair, p.goal, len(p.path)] for p in self.plans], dtype=np.int64)
        plan_points = np.concatenate([p.path for p in self.plans]) if self.plans else np.zeros((0, 2))
        np.savez_compressed(path, time=self.time, finish_time=self.finish_time, plan_index=plan_index.reshape(-1, 4),
                            plan_points=plan_points, meta=np.array(repr(meta)), **self.arrays)
        return path if path.suffix == ".npz" else path.with_suffix(path.suffix + ".npz")

    @classmethod
    def load(cls, path: str | Path) -> Trace:
        """Read a trace written by :meth:`save`."""
        import ast

        with np.load(path, allow_pickle=False) as data:
            meta = ast.literal_eval(str(data["meta"]))
            arrays = {name: data[name] for name in TICK_FIELDS}
            plans, start = [], 0
            for tick, b, goal, k in data["plan_index"]:
                plans.append(Plan(int(tick), int(b), int(goal), data["plan_points"][start:start + k]))
                start += k
            return cls(time=data["time"], finish_time=data["finish_time"], arrays=arrays, plans=tuple(plans),
                       **meta)


class TraceRecorder:
    """Collects ticks of a run; ``finish()`` returns the :class:`Trace`.

    Every field is written straight into a preallocated ``(capacity, B, ...)`` buffer of its final dtype
    (doubled when full), so a tick costs one copy per field and ``finish()`` no stacking.

    Args:
        batch_size: B.
        record_scans: keep every scan (the largest part of a trace); without, the trace's scans are nan.
        capacity: ticks to allocate for at first (e.g. the lap's tick limit, when it is small).
    """

    def __init__(self, batch_size: int, *, record_scans: bool = True, capacity: int = 64):
        self.batch_size = batch_size
        self.record_scans = record_scans
        capacity = max(1, int(capacity))
        self._time = np.empty(capacity)
        self._buffers = {name: np.empty((capacity, batch_size, *shape), dtype=dtype)
                         for name, (dtype, shape) in TICK_FIELDS.items() if name != "scan" or record_scans}
        self._n = 0
        self._plans: list[Plan] = []

    @property
    def n_ticks(self) -> int:
        """Ticks recorded so far."""
        return self._n

    def record(self, time: float, **values: np.ndarray) -> None:
        """One tick: every name of :data:`TICK_FIELDS` with its ``(B, ...)`` value, copied and cast to the field's
        dtype (a one-element field such as ``assistant`` may also come as ``(B,)``)."""
        self.record_values(time, values)

    def record_values(self, time: float, values: Mapping[str, np.ndarray]) -> None:
        """:meth:`record` with the tick's values in a mapping (the loop's own, without repacking keywords)."""
        t = self._n
        if t == len(self._time):
            self._grow()
        try:
            for name, buffer in self._buffers.items():
                value = values[name]
                try:
                    buffer[t] = value
                except ValueError:  # (B,) for a (B, 1) field
                    buffer[t] = np.reshape(value, buffer.shape[1:])
        except KeyError:
            missing = sorted(set(self._buffers) - set(values))
            raise ValueError(f"trace tick without {missing}") from None
        self._time[t] = time
        self._n = t + 1

    def _grow(self) -> None:
        """Double the capacity of every buffer."""
        capacity = 2 * len(self._time)
        self._time = np.concatenate([self._time, np.empty(capacity - len(self._time))])
        for name, buffer in self._buffers.items():
            grown = np.empty((capacity, *buffer.shape[1:]), dtype=buffer.dtype)
            grown[:len(buffer)] = buffer
            self._buffers[name] = grown

    def add_plan(self, wheelchair: int, goal: int, path: np.ndarray) -> None:
        """Remember a plan made at the current tick (a failed plan, None, leaves nothing to remember)."""
        if path is None:
            return
        self._plans.append(Plan(self.n_ticks, wheelchair, goal, np.asarray(path, dtype=np.float64)))

    def finish(self, *, dt: float, course: str, track: tuple[int, ...], drivers: tuple[str, ...],
               assistants: tuple[str, ...], finish_time: np.ndarray) -> Trace:
        """The trace of everything recorded."""
        t = self._n
        arrays = {}
        for name, (dtype, shape) in TICK_FIELDS.items():
            if name in self._buffers:
                arrays[name] = self._buffers[name][:t].copy()  # a copy: the spare capacity is not kept alive
            else:
                arrays[name] = np.full((t, self.batch_size, *shape), np.nan, dtype=dtype)
        return Trace(dt=dt, course=course, track=tuple(track), drivers=tuple(drivers), assistants=tuple(assistants),
                     time=self._time[:t].copy(), arrays=arrays, finish_time=np.asarray(finish_time, dtype=np.float64),
                     plans=tuple(self._plans))
