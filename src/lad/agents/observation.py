"""What the agents see each tick: the robot's own sensing, batched over B wheelchairs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RobotObservation:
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


@dataclass(frozen=True)
class AssistantObservation:
    """What an assistant receives each tick: the robot's sensing plus the driver's stick.

    ``intended`` is what the driver means to do; only the simulated assistant, which stands in for a perfect
    assistant who knows the driver's goal, reads it. Remote and learned assistants must infer intention.
    ``help`` is the driver's help button as the assistant's station shows it (``None``: not shown).
    """

    robot: RobotObservation
    driver: np.ndarray  # (B, 2) normalised joystick the driver executes (after the disability)
    intended: np.ndarray | None = None  # (B, 2) normalised joystick the driver intends (privileged)
    help: np.ndarray | None = None  # (B,) bool the help button
