"""Shared scenes for the local-control tests: small courses built from solid outlines, and a closed loop with
the real simulator."""

from __future__ import annotations

import numpy as np
import pytest

from lad.control.dwa import DriveLimits, DWAConfig, DWAController
from lad.control.failures import ControlStatus
from lad.core.geometry import polygon_segments, rectangle, solid_outline
from lad.sim.simulator import SimConfig, Simulator
from lad.sim.spec_yaml import get_spec
from lad.world.grid import OccupancyGrid

ARTA = get_spec("arta")


def walled(free_outline: np.ndarray, margin: float = 0.2) -> np.ndarray:
    """Segments of a solid block with the polygon ``free_outline (M, 2)`` cut out as free space."""
    lo, hi = free_outline.min(axis=0) - margin, free_outline.max(axis=0) + margin
    return np.vstack([solid_outline(rectangle(lo[0], lo[1], hi[0], hi[1])),
                      polygon_segments(free_outline[::-1] if _ccw(free_outline) else free_outline)])


def _ccw(polygon: np.ndarray) -> bool:
    x, y = polygon[:, 0], polygon[:, 1]
    return float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) > 0


def corridor(length: float = 12.0, width: float = 2.0) -> np.ndarray:
    """A straight corridor along x from -1 to ``length`` - 1, ``width`` wide, centred on y = 0."""
    return walled(rectangle(-1.0, -width / 2, length - 1.0, width / 2))


def doorway(door: float = 1.0) -> np.ndarray:
    """A 2 m corridor (y in [-1, 1], x in [0, 9]) with a ``door`` wide opening at x = 6 in its north wall
    (0.2 m thick) into a room (x in [3, 9], y in [1.2, 5])."""
    half = door / 2
    free = np.array([[0, -1], [9, -1], [9, 1], [6 + half, 1], [6 + half, 1.2], [9, 1.2], [9, 5], [3, 5],
                     [3, 1.2], [6 - half, 1.2], [6 - half, 1], [0, 1]], dtype=float)
    return walled(free)


@pytest.fixture(scope="session")
def arta():
    return ARTA


@pytest.fixture(scope="session")
def limits():
    return DriveLimits.from_spec(ARTA)


def grid_of(segments: np.ndarray) -> OccupancyGrid:
    return OccupancyGrid.from_segments(segments, 0.05)


class Drive:
    """Closed loop of one wheelchair: the DWA commands, the simulator steps; records the run."""

    def __init__(self, segments, config: DWAConfig | None = None, **controller_kwargs):
        self.controller = DWAController(grid_of(segments), DriveLimits.from_spec(ARTA), config,
                                        **controller_kwargs)
        self.sim = Simulator(segments, ARTA, config=SimConfig(scan_noise=False))

    def run(self, start, path, goal, ticks: int = 400):
        """Drive until ARRIVED or ``ticks``; returns a dict of arrays over the ticks driven."""
        self.sim.reset([start], seed=0)
        goal = np.asarray(goal, dtype=float).reshape(1, 3)
        poses, velocities, commands, status, contact, clearance = [], [], [], [], [], []
        for _ in range(ticks):
            state = self.sim.state
            result = self.controller.compute(state.poses, state.velocities, [path], goal)
            poses.append(state.poses[0].copy())
            velocities.append(state.velocities[0].copy())
            commands.append(result.commands[0].copy())
            status.append(int(result.status[0]))
            clearance.append(float(result.clearance[0]))
            if result.status[0] == ControlStatus.ARRIVED:
                contact.append(False)
                break
            contact.append(bool(self.sim.step(result.commands).contact[0]))
        return {k: np.array(v) for k, v in dict(poses=poses, velocities=velocities, commands=commands,
                                                 status=status, contact=contact, clearance=clearance).items()}


@pytest.fixture
def drive():
    return Drive
