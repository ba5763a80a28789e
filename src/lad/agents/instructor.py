"""The instructor (thesis §5.4.1): when a wheelchair has been stuck too long, it is moved past the obstacle.

Stuck means it has stayed within ``min_progress`` of one spot for the last ``patience`` seconds (10 s by
default), judged from positions sampled every ``check_period`` seconds (a person glances, not stares). The
instructor then puts it on the current planned path, ``beyond`` metres past the point of the path closest to
it, facing along the path, where the map leaves room for the footprint; each such move counts one
intervention.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from lad.control.path_geometry import closest_point_on_path, cumulative_length, point_along_path
from lad.core.errors import ConfigError
from lad.core.types import Pose2D
from lad.world.reachability import ConfigurationSpace

# Dtype objects, not the scalar types: numpy converts a type to a dtype on every call (stuck runs every tick).
_FLOAT64, _BOOL = np.dtype(np.float64), np.dtype(np.bool_)


@dataclass(frozen=True, kw_only=True)
class InstructorConfig:
    """When the instructor steps in and where it puts the wheelchair."""

    patience: float = 10.0  # [s] stuck for longer than this triggers an intervention (counted from the lap's
    #   start, the last intervention, or the last goal reached: reaching a goal is progress)
    min_progress: float = 0.3  # [m] moving less than this within `patience` counts as stuck
    beyond: float = 1.0  # [m] along the path past the closest point
    search_step: float = 0.1  # [m] further along the path until the footprint fits
    check_period: float = 1.0  # [s] between two looks at the wheelchairs

    def __post_init__(self) -> None:
        if not 0 < self.check_period <= self.patience:
            raise ConfigError("InstructorConfig", "check_period", self.check_period,
                              f"a time in (0, patience = {self.patience}] seconds")
        for name in ("patience", "min_progress", "beyond", "search_step"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ConfigError("InstructorConfig", name, value, "a positive number")


class Instructor:
    """Watches B wheelchairs for being stuck and tells where to move them.

    Args:
        space: the course's configuration space for the wheelchair's footprint (where the footprint fits, at
            which heading): ``ConfigurationSpace.build(course.grid, footprint)``.
        config: patience and placement.
        dt: [s] the control tick.
    """

    def __init__(self, space: ConfigurationSpace, config: InstructorConfig, dt: float):
        self.space = space
        self.config = config
        self.every = max(1, int(round(config.check_period / dt)))  # ticks between looks
        self.window = max(1, int(round(config.patience / config.check_period)))  # looks spanning the patience
        self._history: np.ndarray | None = None  # (window, B, 2) ring buffer of positions
        self._count = 0  # looks recorded
        self._ticks = 0  # ticks seen
        self._watched = np.zeros(0, dtype=np.int64)  # (B,) ticks since each wheelchair was (re)placed

    def reset(self, positions: np.ndarray) -> None:
        """Start watching wheelchairs at ``positions (B, 2)`` [m]."""
        positions = np.asarray(positions, dtype=np.float64)[:, :2]
        self._history = np.repeat(positions[None], self.window, axis=0)
        self._count = 0
        self._ticks = 0
        self._watched = np.zeros(len(positions), dtype=np.int64)

    def stuck(self, positions: np.ndarray, active: np.ndarray) -> np.ndarray:
        """Record this tick's ``positions (B, 2)``; ``(B,)`` True where an active wheelchair is stuck."""
        assert self._history is not None, "Instructor.reset(positions) first"
        self._ticks += 1
        if self._ticks % self.every:
            return np.zeros(len(positions), _BOOL)
        positions = np.asarray(positions, _FLOAT64)[:, :2]
        if positions.shape != self._history.shape[1:]:
            positions = np.broadcast_to(positions, self._history.shape[1:])  # (the kernel reads B rows)
        quiet = np.empty(len(self._watched), _BOOL)
        _look(self._history, self._count % self.window, positions, self._watched, self.config.min_progress, quiet)
        self._count += 1
        return quiet & active

    def forget(self, b: int, position: np.ndarray) -> None:
        """Wheelchair ``b`` was moved to ``position``: restart its patience there."""
        assert self._history is not None
        self._history[:, b] = np.asarray(position, dtype=np.float64)[:2]
        self._watched[b] = 0

    def placement(self, position: np.ndarray, path: np.ndarray) -> np.ndarray:
        """The pose ``(3,)`` to move a stuck wheelchair at ``position`` to, on ``path (K, 2)``."""
        path = np.asarray(path, dtype=np.float64)
        _, _, arc = closest_point_on_path(np.asarray(position, dtype=np.float64)[:2], path)
        lengths = cumulative_length(path)
        s = arc + self.config.beyond
        while s < lengths[-1]:
            point = point_along_path(path, s)
            pose = Pose2D(float(point[0]), float(point[1]), self._heading(path, lengths, s))
            if not self.space.pose_collides(pose):
                return pose.as_array()
            s += self.config.search_step
        end = path[-1]
        return np.array([end[0], end[1], self._heading(path, lengths, lengths[-1])])

    @staticmethod
    def _heading(path: np.ndarray, lengths: np.ndarray, s: float) -> float:
        i = int(np.clip(np.searchsorted(lengths, s, side="right") - 1, 0, len(path) - 2))
        d = path[i + 1] - path[i]
        return float(np.arctan2(d[1], d[0]))


@nb.njit(cache=True)
def _look(history, slot, positions, watched, min_progress, quiet):
    """One look: ``positions`` ``(B, 2)`` [m] replace the oldest look, ``history[slot]`` of ``(window, B, 2)``,
    ``watched`` ``(B,)`` counts it, and ``quiet`` ``(B,)`` says who has been watched for more than the window and
    stayed within ``min_progress`` of the oldest look at every look since (this one included).

    The distances are numpy's ``hypot`` of the same differences (numba calls the same libm ``hypot``); a nan
    position is never quiet, as nan fails the comparison.
    """
    window = history.shape[0]
    for b in range(history.shape[1]):
        oldest_x, oldest_y = history[slot, b, 0], history[slot, b, 1]
        history[slot, b, 0], history[slot, b, 1] = positions[b, 0], positions[b, 1]
        watched[b] += 1
        within = True
        for w in range(window):
            if not np.hypot(history[w, b, 0] - oldest_x, history[w, b, 1] - oldest_y) < min_progress:
                within = False
        quiet[b] = watched[b] > window and within
