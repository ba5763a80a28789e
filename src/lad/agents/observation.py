"""What the agents see each tick: the robot's own sensing and what people's hands do, batched over B wheelchairs."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class RobotObservation(NamedTuple):
    """The wheelchair's sensing at one tick (localisation on the course's map is assumed, as in the thesis).

    Every agent — driver, assistant, a learned model — decides from this and its own memory of earlier ticks.
    """

    time: float  # [s] since the start of the run
    poses: np.ndarray  # (B, 3) [m, m, rad] base_link in the map frame (localisation)
    velocities: np.ndarray  # (B, 2) [m/s, rad/s] odometry
    scans: np.ndarray  # (B, 720) [m] merged scan in base_link; +inf no return, nan invalid
    contact: np.ndarray  # (B,) bool: the bumper (stopped at an obstacle in the last tick)

    @property
    def batch_size(self) -> int:
        """B."""
        return len(self.poses)


class AssistantObservation(NamedTuple):
    """What an assistant receives each tick: the robot's sensing plus the driver's stick.

    ``intended`` is what the driver means to do; only the simulated assistant, which stands in for a perfect
    assistant who knows the driver's goal, reads it. Remote and learned assistants must infer intention.
    ``help`` is the driver's help button as the assistant's station shows it (``None``: not shown).
    """

    robot: RobotObservation
    driver: np.ndarray  # (B, 2) normalised joystick the driver executes (after the disability)
    intended: np.ndarray | None = None  # (B, 2) normalised joystick the driver intends (privileged)
    help: np.ndarray | None = None  # (B,) bool the help button
    hands: Hands | None = None  # what people do at the seats this tick (None: nobody does anything)


class Hands(NamedTuple):
    """What people's hands do at the B seats during one tick (a person at the driver's or the assistant's
    seat, the help button, the station's switches). Each mask is ``(B,)`` bool, ``None`` where nobody does
    that this tick; a value is read only where its mask is set.

    The person policies of :mod:`lad.agents.person` read these; the simulated agents ignore them.
    """

    driver: np.ndarray | None = None  # (B,) bool: a person holds the driver's stick
    driver_stick: np.ndarray | None = None  # (B, 2) [-1, 1] their [linear, angular], before any disability
    assistant: np.ndarray | None = None  # (B,) bool: a person gives the assistant's stick
    assistant_stick: np.ndarray | None = None  # (B, 2) [-1, 1]
    help: np.ndarray | None = None  # (B,) bool: the help button is under a person's hand
    help_pressed: np.ndarray | None = None  # (B,) bool: and they hold it down
    takeover: np.ndarray | None = None  # (B,) bool: the assistant takes over both axes (presses help)
    off: np.ndarray | None = None  # (B,) bool: assistance switched off (help released, whatever else)
    stop: np.ndarray | None = None  # (B,) bool: command the wheelchair to rest


NOBODY = Hands()
"""A tick in which no person does anything."""
