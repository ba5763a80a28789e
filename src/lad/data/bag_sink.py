"""Streaming a drive into a bag while it happens: a :class:`~lad.triad.lap.TriadLap` sink that writes
one wheelchair's ticks and plans through :class:`~lad.data.bag_writer.BagRecorder`, so a drive with people in
the seats (``lad serve --record``) becomes the same bag a simulated lap would (``record_lap``).

Example:
    >>> with BagRecorder("out/bags/web-1", spec=spec, course=course) as recorder:  # doctest: +SKIP
    ...     lap = triad.start_lap(track, seed=0, sink=BagSink(recorder))
    ...     while not lap.done:
    ...         lap.step()
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from lad.core.errors import BagError
from lad.data.bag_writer import BagRecorder, lap_bag_paths, lap_metadata
from lad.sim.spec import WheelchairSpec
from lad.triad.lap import Tick
from lad.triad.trace import Trace
from lad.world.course import Course


class BagSink:
    """Writes wheelchair ``wheelchair``'s running ticks (and the plans made at them) into ``recorder``.

    Args:
        recorder: an open recorder.
        wheelchair: which wheelchair of the lap's batch.
    """

    def __init__(self, recorder: BagRecorder, wheelchair: int = 0):
        self.recorder, self.wheelchair = recorder, int(wheelchair)

    def __call__(self, tick: Tick) -> None:
        """One tick: its messages if the wheelchair's lap is running, then the plans made at it."""
        b, v = self.wheelchair, tick.values
        if not v["active"][b]:
            return
        self.recorder.write_tick(tick.time, pose=v["pose"][b], velocity=v["velocity"][b], scan=v["scan"][b],
                                 intended=v["intended"][b], executed=v["executed"][b],
                                 assistant=float(v["assistant"][b, 0]), help=bool(v["help"][b]),
                                 command=v["command"][b], gaze=float(v["gaze"][b]), goal=int(v["goal"][b]))
        for wheelchair, _goal, path in tick.plans:
            if wheelchair == b and path is not None:
                self.recorder.write_plan(tick.time, path)


class StreamedLaps:
    """One bag per wheelchair of a batched drive, written while it drives: ``path`` itself for a single lap,
    else ``path/lap-N`` (:func:`~lad.data.bag_writer.lap_bag_paths`, as :func:`~lad.data.bag_writer.record_trace`).

    Use it as a context manager and pass :meth:`sink` to :meth:`~lad.triad.loop.Triad.start_lap`; give the
    finished trace to :meth:`finish` so each bag's metadata says how its lap ended. An exception inside the
    block closes every bag readable and marked incomplete.

    Example:
        >>> with StreamedLaps("out/bags/run", 3, spec=spec, course=course) as bags:  # doctest: +SKIP
        ...     lap = triad.start_lap(track, seed=0, sink=bags.sink)
        ...     while not lap.done:
        ...         lap.step()
        ...     bags.finish(lap.trace())

    Raises:
        BagError: a bag path exists already.
    """

    def __init__(self, path: str | Path, batch_size: int, *, spec: WheelchairSpec, course: Course | None = None,
                 metadata: Mapping[str, str] | None = None, names: Sequence[str] | None = None):
        self.paths = lap_bag_paths(path, batch_size, names)
        for bag in self.paths:
            if bag.exists():
                raise BagError(bag, "exists already", "choose a new --record path or delete the old bag")
        self.metadata = dict(metadata or {})
        self.recorders = [BagRecorder(bag, spec=spec, course=course, metadata=self.metadata) for bag in self.paths]
        self._sinks = [BagSink(recorder, b) for b, recorder in enumerate(self.recorders)]

    def sink(self, tick: Tick) -> None:
        """Every wheelchair's part of one tick into its bag."""
        for sink in self._sinks:
            sink(tick)

    def finish(self, trace: Trace) -> None:
        """Put what was run and how each lap ended (its finish time) into the bags' metadata."""
        for b, recorder in enumerate(self.recorders):
            recorder.metadata.update(lap_metadata(trace, b, self.metadata))

    def __enter__(self) -> StreamedLaps:
        opened = []
        try:
            for recorder in self.recorders:
                opened.append(recorder.open())
        except BaseException:
            for recorder in opened:
                recorder.close(complete=False)
            raise
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        # Every bag is closed even when one cannot be (a full disk fails them all): the first error is raised,
        # unless an error is on its way out already.
        first: BagError | None = None
        for recorder in self.recorders:
            try:
                recorder.close(complete=exc_type is None)
            except BagError as error:
                first = first or error
        if first is not None and exc_type is None:
            raise first
