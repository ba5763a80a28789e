"""Why local control failed: status codes for the batched APIs, typed errors for the convenience ones.

The batched calls (:meth:`lad.control.dwa.DWAController.compute`, the recovery and the checkers) never raise
for a wheelchair that is stuck: they report a :class:`ControlStatus` per wheelchair, because one stuck
wheelchair must not stop the other 63. Single-wheelchair conveniences turn a failing status into the
matching :class:`ControlFailure` subclass with :func:`raise_for_status`, as Navigation2's controller server
turns its plugins' failures into typed exceptions.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from lad.core.errors import LadError


class ControlStatus(IntEnum):
    """Per-wheelchair outcome of one control step (stored as int8 in status arrays)."""

    OK = 0  # a command was found and the wheelchair is under way
    ARRIVED = 1  # at the goal within the goal checker's tolerances and stopped
    NO_VALID_CONTROL = 2  # no sample of the dynamic window is admissible: braking
    NO_PROGRESS = 3  # the distance to go has not shrunk enough for too long
    PATIENCE_EXCEEDED = 4  # a recovery (or the controller) kept failing for longer than its patience
    ESCAPING = 5  # a recovery (the escape back-up) is driving instead of the controller


class ControlFailure(LadError):
    """Base of the local control's failures; ``status`` is the code, ``index`` the wheelchair in the batch.

    Args:
        message: what happened, for people.
        index: which wheelchair of the batch failed.
        pose: its ``[x, y, yaw]`` when known, quoted in the message.
    """

    status: ControlStatus = ControlStatus.OK

    def __init__(self, message: str, *, index: int = 0, pose=None):
        self.index = int(index)
        self.pose = None if pose is None else [round(float(p), 3) for p in np.ravel(pose)]
        where = f"wheelchair {self.index}" + (f" at {self.pose}" if self.pose is not None else "")
        super().__init__(f"{where}: {message}")


class NoValidControl(ControlFailure):
    """Every velocity the wheelchair can reach next would bring its footprint into an obstacle."""

    status = ControlStatus.NO_VALID_CONTROL


class FailedToMakeProgress(ControlFailure):
    """The wheelchair has not come closer to its goal along the path for longer than allowed."""

    status = ControlStatus.NO_PROGRESS


class PatienceExceeded(ControlFailure):
    """A recovery did not finish within its timeout (or control kept failing beyond its patience)."""

    status = ControlStatus.PATIENCE_EXCEEDED


_FAILURES: dict[ControlStatus, tuple[type[ControlFailure], str]] = {
    ControlStatus.NO_VALID_CONTROL: (NoValidControl, "no admissible velocity in the dynamic window"),
    ControlStatus.NO_PROGRESS: (FailedToMakeProgress, "no progress towards the goal"),
    ControlStatus.PATIENCE_EXCEEDED: (PatienceExceeded, "recovery timed out"),
}


def failure_for(status: int) -> type[ControlFailure] | None:
    """The failure type a status code stands for, or None for OK, ARRIVED and ESCAPING."""
    entry = _FAILURES.get(ControlStatus(int(status)))
    return None if entry is None else entry[0]


def raise_for_status(status, *, pose=None) -> None:
    """Raise the failure of the first wheelchair whose status ``(B,)`` is a failure; return if none is.

    Args:
        status: ``(B,)`` ControlStatus codes.
        pose: optional ``(B, 3)`` poses, quoted in the message.
    """
    status = np.atleast_1d(np.asarray(status))
    for index, code in enumerate(status.tolist()):
        entry = _FAILURES.get(ControlStatus(int(code)))
        if entry is not None:
            error_type, message = entry
            where = None if pose is None else np.asarray(pose).reshape(-1, 3)[index]
            raise error_type(message, index=index, pose=where)
