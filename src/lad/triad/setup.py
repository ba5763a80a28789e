"""What every lap of a triad shares and never changes: :class:`TriadSetup` (the course, the wheelchair, the
settings, the planner's cache, the safety layer's geometry).

One setup serves any number of laps, one after another or side by side: each lap's changing part is its own
:class:`~lad.triad.state.LapState`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from lad.agents.assistant import Assistant
from lad.agents.disability import Disability
from lad.agents.gaze import GazeConfig
from lad.agents.instructor import InstructorConfig
from lad.agents.optimal_driver import OptimalDriverConfig
from lad.agents.person import PersonDriver
from lad.control.arbitration import ArbitrationConfig
from lad.control.dwa import DriveLimits
from lad.control.planner import Planner
from lad.control.safety import SafetyConfig, SafetyFilter
from lad.core.errors import ConfigError
from lad.core.segment_index import SegmentIndex, build_segment_index
from lad.sim.lidar import LidarRig
from lad.sim.simulator import SimConfig
from lad.sim.spec import WheelchairSpec
from lad.world.course import Course
from lad.world.reachability import ConfigurationSpace


@dataclass(frozen=True, kw_only=True)
class TriadConfig:
    """Everything about the interaction except who sits where."""

    sim: SimConfig = field(default_factory=SimConfig)
    driver: OptimalDriverConfig = field(default_factory=OptimalDriverConfig)
    arbitration: ArbitrationConfig = field(default_factory=ArbitrationConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    instructor: InstructorConfig = field(default_factory=InstructorConfig)
    gaze: GazeConfig = field(default_factory=GazeConfig)
    max_lap_time: float = 600.0  # [s] a lap not finished by then is cut off (its lap time is nan)
    record_scans: bool = True  # keep every scan in the trace (the largest part of it)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.max_lap_time) and self.max_lap_time > 0):
            raise ConfigError("TriadConfig", "max_lap_time", self.max_lap_time, "a positive time [s]")


@dataclass(frozen=True, kw_only=True)
class TriadSetup:
    """The unchanging part of a triad's laps (build it with :meth:`build`).

    Attributes:
        course: the course.
        spec: the wheelchair model.
        config: the interaction's settings.
        limits: the spec's drive limits.
        planner: the optimal drivers' planner, with every goal's cost-to-go field cached.
        space: the course's configuration space for the footprint (the instructor's placements).
        safety: the safety layer (its footprint and scan geometry).
        walls: the index of the course's segments (the simulator's dynamics and lidar).
        rig: the lidar rig.
        hands: the driver's stick under people's hands (:class:`~lad.agents.person.PersonDriver`).
        disabilities: disabilities by the drivers' names, used instead of the catalogue's.
        make_remote: builds a remote assistant for a seat that names one (``None``: none can be made).
        lookahead_vertices: plan vertices the gaze looks ahead.
    """

    course: Course
    spec: WheelchairSpec
    config: TriadConfig
    limits: DriveLimits
    planner: Planner
    space: ConfigurationSpace
    safety: SafetyFilter
    walls: SegmentIndex
    rig: LidarRig
    hands: PersonDriver
    disabilities: Mapping[str, Disability]
    make_remote: Callable[[], Assistant] | None
    lookahead_vertices: int

    @classmethod
    def build(cls, course: Course, spec: WheelchairSpec, config: TriadConfig | None = None, *,
              disabilities: Mapping[str, Disability] | None = None,
              make_remote: Callable[[], Assistant] | None = None) -> TriadSetup:
        """The setup of ``spec`` on ``course``: plans every goal's cost-to-go field once."""
        config = config or TriadConfig()
        limits = DriveLimits.from_spec(spec)
        planner = Planner(course.grid, limits.footprint, config.driver.planner)
        planner.precompute(np.array([g.as_array() for g in course.goals.values()]))
        scan_angles = 2 * np.pi * np.arange(720) / 720  # the merged scan's channels in base_link
        safety = SafetyFilter(spec.footprint, scan_angles, limits.as_array(), config.safety, scanners=spec.scanners)
        segments = np.ascontiguousarray(course.segments, dtype=np.float64).reshape(-1, 4)
        return cls(course=course, spec=spec, config=config, limits=limits, planner=planner,
                   space=ConfigurationSpace.build(course.grid, spec.footprint), safety=safety,
                   walls=build_segment_index(segments), rig=LidarRig.from_wheelchair(spec), hands=PersonDriver(),
                   disabilities=dict(disabilities or {}), make_remote=make_remote,
                   lookahead_vertices=int(config.gaze.lookahead / config.driver.planner.waypoint_spacing))

    @property
    def dt(self) -> float:
        """[s] the control tick."""
        return self.config.sim.dt
