"""The study's stimuli: recorded drives from one start pose to one of several numbered goals (thesis §3.4.1).

The thesis recorded two able-bodied drivers, impaired by a simulated hand tremor on a force-feedback joystick,
reaching nine goals of an obstacle course; the recordings were then played back to the participants. Here the
drives come from the simulated triadic interaction (a catalogue driver with a tremor, no assistant), seeded and
cached as :class:`~lad.triad.trace.Trace` files, or from bags and traces a user recorded.

A :class:`Drive` holds what a remote assistant could see of one drive, tick by tick: the wheelchair's pose and
odometry (map and localisation), the driver's stick (haptic pairing), the driver's head yaw (gaze), and the
scans (the map, the 3-D view). It also knows its true goal, which the study hides from the participant.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lad.core.errors import InputError
from lad.triad.trace import Trace
from lad.world.course import Course

#: The catalogue disability with a tremor (``lad disability list``: "6 Hz tremor strongest at rest").
TREMOR_DRIVER = "driver-4"
#: Default course, start goal and candidate goals: the test course's cluttered room; nine goals as in the thesis.
DEFAULT_COURSE = "test"
DEFAULT_START = 3
DEFAULT_GOALS = (1, 2, 4, 5, 6, 7, 8, 9, 10)


@dataclass(frozen=True, eq=False)
class Drive:
    """One recorded drive from a start pose to its goal, ``T`` ticks of ``dt`` seconds.

    Attributes:
        name: identifier, e.g. ``"g6-r1"`` (goal 6, repetition 1) or a bag's directory name.
        course: the course's name.
        goal: the true goal id (hidden from participants).
        start: the start goal id (0 when the drive did not start on a goal).
        time: ``(T,)`` [s] since the start of the drive.
        pose: ``(T, 3)`` [m, m, rad] base_link in the map frame.
        velocity: ``(T, 2)`` [m/s, rad/s] odometry.
        stick: ``(T, 2)`` [-1, 1] the driver's stick ``[linear, angular]`` after the disability.
        gaze: ``(T,)`` [rad] the driver's head yaw in base_link.
        scan: ``(T, 720)`` float32 [m] merged scans, channel 0 ahead, counter-clockwise (REP 117 inf/nan).
        range_max: [m] the scan's maximum range.
        duration: [s] the time the driver took to reach the goal (the denominator of the fraction of time).
        interventions: how often the instructor moved the stuck wheelchair during the drive (a jump).
    """

    name: str
    course: str
    goal: int
    start: int
    time: np.ndarray  # (T,) [s]
    pose: np.ndarray  # (T, 3)
    velocity: np.ndarray  # (T, 2)
    stick: np.ndarray  # (T, 2)
    gaze: np.ndarray  # (T,)
    scan: np.ndarray  # (T, 720)
    range_max: float
    duration: float
    interventions: int = 0

    def __post_init__(self) -> None:
        t = len(self.time)
        for field_name, shape in (("pose", (t, 3)), ("velocity", (t, 2)), ("stick", (t, 2)), ("gaze", (t,))):
            if np.shape(getattr(self, field_name)) != shape:
                raise InputError(self.name, field_name, np.shape(getattr(self, field_name)), f"shape {shape}")
        if t < 2:
            raise InputError(self.name, "time", t, "a drive of at least 2 ticks")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(self.name, "duration", self.duration, "a positive time [s]")

    @property
    def n_ticks(self) -> int:
        """T."""
        return len(self.time)

    @property
    def dt(self) -> float:
        """[s] the median tick period."""
        return float(np.median(np.diff(self.time)))


def drive_from_trace(trace: Trace, b: int = 0, *, name: str | None = None, range_max: float | None = None) -> Drive:
    """Wheelchair ``b``'s drive in a trace of a two-goal track ``(start, goal)``: its ticks until the goal.

    ``range_max`` [m] is the scan's nominal range (``lad.data.bag_writer.scan_range_limits(spec)``); by default the
    longest reading of the drive, rounded up to the metre.

    Raises:
        InputError: the trace's track is not two goals long, or the lap did not reach the goal.
    """
    if len(trace.track) != 2:
        raise InputError(f"trace of {trace.course}", "track", trace.track,
                         "a drive from a start goal to one goal, (start, goal)")
    if not math.isfinite(trace.finish_time[b]):
        raise InputError(f"trace of {trace.course}", "finish_time", "nan",
                         "a drive that reached its goal (raise TriadConfig.max_lap_time or choose another seed)")
    ticks = np.flatnonzero(trace.lap_ticks(b))
    a = trace.arrays
    t0 = float(trace.time[ticks[0]])
    start, goal = (int(g) for g in trace.track)
    return Drive(name=name or f"g{goal}", course=trace.course, goal=goal, start=start,
                 time=trace.time[ticks] - t0, pose=a["pose"][ticks, b].copy(), velocity=a["velocity"][ticks, b].copy(),
                 stick=a["executed"][ticks, b].copy(), gaze=a["gaze"][ticks, b].astype(np.float64),
                 scan=a["scan"][ticks, b].astype(np.float32), range_max=range_max or _range_max(a["scan"][ticks, b]),
                 duration=float(trace.finish_time[b]) - t0, interventions=int(a["intervention"][ticks, b].sum()))


def _range_max(scan: np.ndarray) -> float:
    finite = scan[np.isfinite(scan)]
    return float(np.ceil(finite.max())) if finite.size else 10.0


def drive_from_bag(path: str | Path, course: Course) -> Drive:
    """A drive read from a bag in lad's format (``lad record``): ``/odom``, ``/scan``, ``/joy``, ``/gaze`` and
    the goal on ``/goal`` (the last goal published is the drive's goal, matched to the nearest goal of ``course``).

    Raises:
        BagError: unreadable bag or missing topics.
    """
    from lad.core.errors import BagError
    from lad.data.bag_reader import open_bag

    path = Path(path)
    wanted = ("/odom", "/scan", "/joy", "/gaze", "/goal")
    columns: dict[str, list] = {topic: [] for topic in wanted}
    range_max = 10.0
    with open_bag(path) as reader:
        connections = [c for c in reader.connections if c.topic in wanted]
        found = {c.topic for c in connections}
        missing = [t for t in ("/odom", "/scan", "/joy", "/goal") if t not in found]
        if missing:
            raise BagError(path, f"missing topic(s) {', '.join(missing)}",
                           "record the drive with `lad record` (lad's topics) or pass a trace file instead")
        for connection, log_time, raw in reader.messages(connections=connections):
            m = reader.deserialize(raw, connection.msgtype)
            topic = connection.topic
            if topic == "/odom":
                p, q, tw = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
                yaw = 2 * math.atan2(q.z, q.w)
                columns[topic].append((log_time, p.x, p.y, yaw, tw.linear.x, tw.angular.z))
            elif topic == "/scan":
                range_max = float(m.range_max)
                columns[topic].append((log_time, np.asarray(m.ranges, dtype=np.float32)))
            elif topic == "/joy":
                columns[topic].append((log_time, float(m.axes[1]), float(m.axes[0])))  # axes [angular, linear]
            elif topic == "/gaze":
                columns[topic].append((log_time, float(m.yaw)))
            else:
                columns[topic].append((log_time, m.pose.position.x, m.pose.position.y))
    odom = np.array(columns["/odom"])
    if len(odom) < 2:
        raise BagError(path, "has fewer than two /odom messages", "record a longer drive")
    stamps = odom[:, 0]

    def nearest(rows: list, n: int) -> np.ndarray:
        """``(T, n)`` the first sample at or after each odometry stamp (lad's bags stamp a tick's messages alike)."""
        if not rows:
            return np.zeros((len(stamps), n))
        at = np.array([r[0] for r in rows])
        idx = np.clip(np.searchsorted(at, stamps), 0, len(at) - 1)
        return np.array([r[1:] for r in rows], dtype=np.float64).reshape(-1, n)[idx]

    scan_rows = columns["/scan"]
    scan_at = np.array([r[0] for r in scan_rows])
    scan = np.stack([scan_rows[i][1] for i in np.clip(np.searchsorted(scan_at, stamps), 0, len(scan_rows) - 1)])
    stick = nearest(columns["/joy"], 2)
    gaze = nearest(columns["/gaze"], 1).ravel()
    gx, gy = columns["/goal"][-1][1:]
    ids = course.goal_ids
    xy = course.goal_array()[:, :2]
    goal = int(ids[int(np.argmin(np.hypot(xy[:, 0] - gx, xy[:, 1] - gy)))])
    start_d = np.hypot(xy[:, 0] - odom[0, 1], xy[:, 1] - odom[0, 2])
    start = int(ids[int(np.argmin(start_d))]) if start_d.min() < 0.5 else 0
    time = (stamps - stamps[0]) * 1e-9
    return Drive(name=path.name, course=course.name, goal=goal, start=start, time=time, pose=odom[:, 1:4].copy(),
                 velocity=odom[:, 4:6].copy(), stick=stick, gaze=gaze, scan=scan, range_max=range_max,
                 duration=float(time[-1]))


def load_drive(path: str | Path, course: Course) -> Drive:
    """A drive from a trace file (``*.npz``, :meth:`Trace.save`, a two-goal track) or a bag directory / ``.mcap``."""
    path = Path(path)
    if not path.exists():
        raise InputError("study", "drive", str(path), "an existing trace file (.npz) or bag")
    if path.suffix == ".npz":
        return drive_from_trace(Trace.load(path), name=path.stem)
    return drive_from_bag(path, course)


@dataclass(frozen=True, kw_only=True)
class StimulusSpec:
    """Which drives to generate: a tremor driver from ``start`` to each of ``goals``, ``repetitions`` times.

    Attributes:
        course: a built-in course name (or course YAML file).
        start: the start goal id.
        goals: the candidate goals shown numbered to participants; one drive set per goal.
        repetitions: drives per goal (the thesis recorded two drivers).
        driver: the catalogue driver (``lad disability list``) or a disability file; the default has a tremor.
        wheelchair: the wheelchair spec.
        seed: the seed of the first repetition (repetition ``r`` of goal ``g`` uses a seed derived from both).
        max_drive_time: [s] a drive not finished by then is recorded with the next seed instead.
        candidates: drives simulated (seed after seed) for one repetition; the finished one with the fewest
            instructor interventions is kept (the first on ties; a drive without any stops the search). An
            intervention moves the stuck chair along its plan: a jump in the playback that also tells of the
            goal. The catalogue's tremor driver needs the instructor on most drives of the built-in courses, so
            some drives keep one or more (each counts them, ``Drive.interventions``).
    """

    course: str = DEFAULT_COURSE
    start: int = DEFAULT_START
    goals: tuple[int, ...] = DEFAULT_GOALS
    repetitions: int = 2
    driver: str = TREMOR_DRIVER
    wheelchair: str = "arta"
    seed: int = 0
    max_drive_time: float = 240.0  # [s]
    candidates: int = 3

    def __post_init__(self) -> None:
        if self.start in self.goals:
            raise InputError("StimulusSpec", "goals", self.goals, f"goals other than the start goal {self.start}")
        if len(self.goals) < 2 or len(set(self.goals)) != len(self.goals):
            raise InputError("StimulusSpec", "goals", self.goals, "at least two distinct goal ids")
        if self.repetitions < 1:
            raise InputError("StimulusSpec", "repetitions", self.repetitions, "at least 1")
        if self.candidates < 1:
            raise InputError("StimulusSpec", "candidates", self.candidates, "at least 1")

    def key(self) -> str:
        """A short hash of everything that decides the drives (the cache's file names); a disability file's
        contents count, so an edited file makes new drives."""
        from lad.agents.disability_yaml import disability_document, is_disability_file, read_disability_file

        driver: object = self.driver
        if is_disability_file(driver):
            file = read_disability_file(driver)
            driver = (driver, repr(disability_document(file.character, scale=file.scale)))
        text = repr((self.course, self.start, driver, self.wheelchair, self.seed, self.max_drive_time,
                     self.candidates))
        return hashlib.sha1(text.encode()).hexdigest()[:10]


def drive_seed(spec: StimulusSpec, goal: int, repetition: int, attempt: int) -> int:
    """The seed of one drive: a function of the spec's seed, the goal, the repetition and the attempt."""
    return int(np.random.SeedSequence([spec.seed, goal, repetition, attempt]).generate_state(1)[0])


def generate_drives(spec: StimulusSpec, cache: str | Path, *, progress: Callable[[str], None] | None = None,
                    max_attempts: int = 8) -> list[Drive]:
    """The drives of ``spec``, simulated once and cached in ``cache`` as trace files (reused when present).

    Returns:
        ``len(goals) * repetitions`` drives, goal by goal, named ``g<goal>-r<repetition>``.

    Raises:
        InputError: no drive of a repetition reached its goal within ``max_attempts`` seeds.
    """
    from lad.data.bag_writer import scan_range_limits
    from lad.sim.spec_yaml import get_spec
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.world.catalogue import get_course

    cache = Path(cache)
    cache.mkdir(parents=True, exist_ok=True)
    range_max = scan_range_limits(get_spec(spec.wheelchair))[1]
    triad = None
    drives = []
    for goal in spec.goals:
        for r in range(1, spec.repetitions + 1):
            path = cache / f"{spec.course}-{spec.key()}-s{spec.start}-g{goal}-r{r}.npz"
            name = f"g{goal}-r{r}"
            if path.exists():
                drives.append(drive_from_trace(Trace.load(path), name=name, range_max=range_max))
                continue
            if triad is None:
                course = get_course(spec.course)
                for g in (spec.start, *spec.goals):
                    if g not in course.goals:
                        raise InputError(spec.course, "goal", g, f"goal ids of the course: {list(course.goal_ids)}")
                triad = Triad(course, get_spec(spec.wheelchair), [Seat(driver=spec.driver)],
                              TriadConfig(max_lap_time=spec.max_drive_time))
            best, tried = None, 0
            for attempt in range(max_attempts):
                if tried == spec.candidates or (best is not None and not best.intervention[:, 0].any()):
                    break
                if progress is not None:
                    progress(f"drive {name} (seed {attempt + 1})")
                trace = triad.run_lap((spec.start, goal), seed=drive_seed(spec, goal, r, attempt))
                if not math.isfinite(trace.finish_time[0]):
                    continue  # did not finish: another seed, not counted as a candidate
                tried += 1
                if best is None or trace.intervention[:, 0].sum() < best.intervention[:, 0].sum():
                    best = trace
            if best is None:
                raise InputError(spec.course, f"drive to goal {goal}", f"unfinished in {max_attempts} seeds",
                                 "a drive that reaches its goal: raise max_drive_time or pick other goals")
            trace = best
            trace.save(path)
            drives.append(drive_from_trace(trace, name=name, range_max=range_max))
    return drives


def goals_of(drives: Sequence[Drive]) -> tuple[int, ...]:
    """The distinct true goals of ``drives``, sorted."""
    return tuple(sorted({d.goal for d in drives}))
