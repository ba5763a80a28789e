"""When a simulated driver asks for help (thesis §4.1.3): always, never, or past a threshold.

:class:`HelpSource` is what presses a seat's help button: a :class:`HelpPolicy`, or a person's hand
(:class:`lad.agents.person.PersonHelp`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numba as nb
import numpy as np

from lad.core.errors import ConfigError
from lad.core.registry import Registry

if TYPE_CHECKING:
    from lad.agents.observation import Hands


@runtime_checkable
class HelpSource(Protocol):
    """What presses the help buttons of a batch each tick."""

    @property
    def uses_obstacle_distance(self) -> bool:
        """Whether :meth:`request` reads ``obstacle_distance`` (else it may be ``None``)."""

    def request(self, path_distance: np.ndarray, obstacle_distance: np.ndarray | None, held_until: np.ndarray,
                time: float, hands: Hands) -> tuple[np.ndarray, np.ndarray]:
        """The buttons ``(B,)`` bool for this tick and the updated hold times ``(B,)`` [s] (see
        :func:`request_help` for the arguments; ``hands`` is what people do this tick)."""


@dataclass(frozen=True, kw_only=True)
class HelpPolicy:
    """A help-request policy; ``kind`` is ``always``, ``never`` or ``threshold``.

    ``threshold``: help is on while the tracking error (distance from the planned path) exceeds
    ``path_distance`` or the nearest scan reading is closer than ``obstacle_distance``; it stays on for at
    least ``hold`` seconds once pressed, as a person keeps the button down rather than tapping it.
    """

    kind: str = "always"
    path_distance: float = 0.3  # [m]
    obstacle_distance: float = 0.6  # [m]
    hold: float = 1.0  # [s]

    def __post_init__(self) -> None:
        if self.kind not in POLICIES:
            raise ConfigError("HelpPolicy", "kind", self.kind, "one of " + ", ".join(POLICIES.names()))
        for name in ("path_distance", "obstacle_distance", "hold"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError("HelpPolicy", name, value, "a non-negative number")

    @property
    def uses_obstacle_distance(self) -> bool:
        """Whether :func:`request_help` reads the obstacle distance for this policy (only ``threshold`` does)."""
        return self.kind not in ("always", "never")

    def request(self, path_distance: np.ndarray, obstacle_distance: np.ndarray | None, held_until: np.ndarray,
                time: float, hands: Hands | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:func:`request_help` with this policy (a simulated driver: people's ``hands`` play no part)."""
        return request_help(self, path_distance, obstacle_distance, held_until, time)


# A dtype object, not the scalar type: numpy converts a type to a dtype on every call.
_BOOL = np.dtype(np.bool_)

POLICIES: Registry[str] = Registry("help policy")
for _kind, _summary in (("always", "the driver holds the help button all the time"),
                        ("never", "the driver never asks for help"),
                        ("threshold", "help while off the path or close to an obstacle")):
    POLICIES.register(_kind, _summary)


@nb.njit(cache=True)
def nearest_reading(scans: np.ndarray) -> np.ndarray:
    """[m] the nearest valid reading of each scan ``(B, C)``, ``(B,)``; ``inf`` where none is finite.

    The obstacle distance of the ``threshold`` policy (``nan`` and ``+inf`` readings are no obstacle).
    """
    nearest = np.empty(scans.shape[0])
    for b in range(scans.shape[0]):
        best = np.inf
        for k in range(scans.shape[1]):
            r = scans[b, k]
            if np.isfinite(r) and r < best:
                best = r
        nearest[b] = best
    return nearest


def request_help(policy: HelpPolicy, path_distance: np.ndarray, obstacle_distance: np.ndarray | None,
                 held_until: np.ndarray, time: float) -> tuple[np.ndarray, np.ndarray]:
    """The help flags ``(B,)`` for this tick and the updated ``held_until`` times ``(B,)`` [s].

    Args:
        policy: the policy.
        path_distance: ``(B,)`` [m] from the current planned path.
        obstacle_distance: ``(B,)`` [m] to the nearest valid scan reading (:func:`nearest_reading`); may be
            ``None`` when the policy does not use it (``policy.uses_obstacle_distance``).
        held_until: ``(B,)`` [s] until when the button stays pressed (from earlier ticks).
        time: [s] now.
    """
    n = len(path_distance)
    if policy.kind == "always":
        pressed = np.empty(n, _BOOL)
        pressed.fill(True)  # np.ones is written in Python: three times the cost, every tick
        return pressed, held_until
    if policy.kind == "never":
        return np.zeros(n, _BOOL), held_until
    trigger = (path_distance > policy.path_distance) | (obstacle_distance < policy.obstacle_distance)
    held_until = np.where(trigger, time + policy.hold, held_until)
    return trigger | (time < held_until), held_until
