"""Streaming a drive into a bag while it happens: a :class:`~lad.triad.session.TriadSession` sink that writes
one wheelchair's ticks and plans through :class:`~lad.data.bag_writer.BagRecorder`, so a drive with people in
the seats (``lad serve --record``) becomes the same bag a simulated lap would (``record_lap``).

Example:
    >>> with BagRecorder("out/bags/web-1", spec=spec, course=course) as recorder:  # doctest: +SKIP
    ...     session = triad.start_lap(track, seed=0, sink=BagSink(recorder))
    ...     while not session.done:
    ...         session.step()
"""

from __future__ import annotations

from lad.data.bag_writer import BagRecorder
from lad.triad.session import Tick


class BagSink:
    """Writes wheelchair ``wheelchair``'s running ticks (and the plans made at them) into ``recorder``.

    Args:
        recorder: an open recorder.
        wheelchair: which wheelchair of the session's batch.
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
