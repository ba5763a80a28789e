"""A demonstration: the time-stamped signals of one lap, wherever they came from (a trace or a bag).

Both sources meet here, so a dataset built from a simulated lap and one built from that lap's bag go through
the same code from this point on. :func:`synchronise` turns a demonstration into frames at a fixed rate
(thesis §5.2: nearest sample; nearest previous sample for command topics) and merges several scanners into
one 720-channel scan (:mod:`lad.data.scan_merge`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lad.core.errors import BagError
from lad.data.scan_merge import merge_scans
from lad.sim.scanner import ScannerSpec
from lad.sim.spec import WheelchairSpec
from lad.triad.trace import Trace

N_CHANNELS = 720
DATASET_RATE = 10.0  # [Hz] (thesis §5.2: the rate of the slowest source, the laser scanners)


@dataclass(frozen=True)
class Signal:
    """Samples of one signal: ``stamps (N,) int64`` [ns], strictly in time order, and ``values (N, ...)``."""

    stamps: np.ndarray  # (N,) int64 [ns]
    values: np.ndarray  # (N, ...)

    def __post_init__(self) -> None:
        if len(self.stamps) != len(self.values):
            raise ValueError(f"{len(self.stamps)} stamps for {len(self.values)} values")

    def __len__(self) -> int:
        return len(self.stamps)


@dataclass(frozen=True)
class ScanSource:
    """One scanner's scans and where it sits: ``scanner`` gives the beams and the mount in base_link."""

    signal: Signal  # values (N, n_beams) float32 [m], REP 117 inf/nan
    scanner: ScannerSpec


@dataclass(frozen=True)
class Demonstration:
    """The signals of one lap, in lad's units.

    Attributes:
        source: where it came from (a bag path, or ``trace:<course>:<wheelchair>``), quoted in errors.
        course: the physical course it was driven on (the dataset's task, and its split).
        scans: one or more scanners.
        range_max: [m] the scan's nominal maximum range (what an empty group of channels reads).
        driver: values (N, 2) float32 ``[linear, angular]`` the driver's stick in [-1, 1].
        assistant: values (N,) float32 the assistant's angular stick in [-1, 1] (the target), or None for a
            driver-only recording (people driving without an assistant: good for the driver columns, not for
            learning an assistant).
        help: values (N,) bool, the help button.
        gaze: values (N,) float64 [rad] the driver's gaze yaw in base_link, or None.
        intended: values (N, 2) float32 ``[linear, angular]`` the driver's intended stick before the disability
            (in simulation the optimal command: LUPI's privileged signal), or None.
        weight: values (N,) float32, a per-sample factor of the dataset's sample weights (nearest previous),
            or None (1 everywhere): a correction's round weight, 0 on the context before it
            (:mod:`lad.data.corrections`).
        metadata: what was run (driver, assistant, seed, ...), strings.
    """

    source: str
    course: str
    scans: tuple[ScanSource, ...]
    range_max: float
    driver: Signal
    assistant: Signal | None
    help: Signal
    gaze: Signal | None = None
    intended: Signal | None = None
    metadata: dict[str, str] = field(default_factory=dict)
    weight: Signal | None = None


@dataclass(frozen=True)
class Frames:
    """A demonstration at a fixed rate: ``N`` frames."""

    time: np.ndarray  # (N,) [s] since the first frame
    scan: np.ndarray  # (N, 720) float32 [m] merged, inf/nan kept
    driver: np.ndarray  # (N, 2) float32 [-1, 1]
    assistant: np.ndarray | None  # (N,) float32 [-1, 1]; None: a driver-only recording
    help: np.ndarray  # (N,) bool
    gaze: np.ndarray | None  # (N,) float32 [rad]
    range_max: float  # [m]
    intended: np.ndarray | None = None  # (N, 2) float32 [-1, 1]
    weight: np.ndarray | None = None  # (N,) float32, a factor of the sample weights; None: 1

    def __len__(self) -> int:
        return len(self.time)


def merged_scanner(range_min: float, range_max: float) -> ScannerSpec:
    """The merged scan as a scanner: 720 beams over 360° at base_link's origin, channel 0 straight ahead."""
    return ScannerSpec(name="base_link", x=0.0, y=0.0, yaw=0.0, angle_min=0.0,
                       angle_increment=2 * math.pi / N_CHANNELS, n_beams=N_CHANNELS,
                       range_min=range_min, range_max=range_max)


def demonstration_from_trace(trace: Trace, b: int, spec: WheelchairSpec) -> Demonstration:
    """Wheelchair ``b``'s lap of ``trace`` (its active ticks), as a bag of it would give it back."""
    from lad.data.bag_writer import lap_metadata, scan_range_limits
    from lad.data.messages import seconds_to_ns

    ticks = np.flatnonzero(trace.lap_ticks(b))
    stamps = np.array([seconds_to_ns(t) for t in trace.time[ticks]], dtype=np.int64)
    a = trace.arrays
    range_min, range_max = scan_range_limits(spec)

    def signal(values: np.ndarray) -> Signal:
        return Signal(stamps, values)

    return Demonstration(
        source=f"trace:{trace.course}:{b}", course=trace.course,
        scans=(ScanSource(signal(a["scan"][ticks, b].astype(np.float32)), merged_scanner(range_min, range_max)),),
        range_max=range_max,
        driver=signal(a["executed"][ticks, b].astype(np.float32)),
        assistant=signal(a["assistant"][ticks, b, 0].astype(np.float32)),
        help=signal(a["help"][ticks, b].astype(bool)),
        gaze=signal(a["gaze"][ticks, b].astype(np.float64)),
        intended=signal(a["intended"][ticks, b].astype(np.float32)),
        metadata={**lap_metadata(trace, b), "lad.wheelchair": spec.name})


def nearest_index(stamps: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Index of the sample nearest each grid time (ties go to the earlier sample); ``stamps`` sorted."""
    right = np.clip(np.searchsorted(stamps, grid, side="left"), 0, len(stamps) - 1)
    left = np.clip(right - 1, 0, len(stamps) - 1)
    take_left = np.abs(grid - stamps[left]) <= np.abs(stamps[right] - grid)
    return np.where(take_left, left, right)


def previous_index(stamps: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Index of the latest sample at or before each grid time (the first sample before the first one)."""
    return np.clip(np.searchsorted(stamps, grid, side="right") - 1, 0, len(stamps) - 1)


def synchronise(demo: Demonstration, rate: float = DATASET_RATE) -> Frames:
    """Frames at ``rate`` [Hz] from the first time every signal has a sample to the last scan.

    Scans and gaze take the nearest sample; the driver's (executed and intended) and assistant's sticks and the
    help button (command topics) the nearest previous one. Several scanners are merged frame by frame.

    Raises:
        BagError: a signal has no samples, or the signals do not overlap in time.
    """
    period = int(round(1e9 / rate))  # [ns]
    named = {"driver": demo.driver, "help": demo.help}
    if demo.assistant is not None:
        named["assistant"] = demo.assistant
    named.update({f"scan {s.scanner.name}": s.signal for s in demo.scans})
    if demo.gaze is not None:
        named["gaze"] = demo.gaze
    if demo.intended is not None:
        named["intended"] = demo.intended
    for name, sig in named.items():
        if len(sig) == 0:
            raise BagError(demo.source, f"the {name} signal has no samples", "record a longer run")
    start = max(int(sig.stamps[0]) for sig in named.values())
    end = min(int(s.signal.stamps[-1]) for s in demo.scans)
    if end < start:
        raise BagError(demo.source, "the scans end before every signal has started",
                       "check that the topics of the topic map were recorded at the same time")
    grid = start + period * np.arange((end - start) // period + 1, dtype=np.int64)  # (N,) [ns]
    raw = [_take(s.signal.values, nearest_index(s.signal.stamps, grid)) for s in demo.scans]
    if len(demo.scans) == 1 and _is_merged_layout(demo.scans[0].scanner):
        scan = np.asarray(raw[0], dtype=np.float32)
    else:
        scan = merge_scans(raw, [s.scanner for s in demo.scans], N_CHANNELS)
    gaze = None
    if demo.gaze is not None:
        gaze = demo.gaze.values[nearest_index(demo.gaze.stamps, grid)].astype(np.float32)
    intended = assistant = None
    if demo.intended is not None:
        intended = demo.intended.values[previous_index(demo.intended.stamps, grid)].astype(np.float32)
    if demo.assistant is not None:
        assistant = demo.assistant.values[previous_index(demo.assistant.stamps, grid)].astype(np.float32)
    return Frames(time=(grid - grid[0]) / 1e9, scan=scan,
                  driver=demo.driver.values[previous_index(demo.driver.stamps, grid)].astype(np.float32),
                  assistant=assistant,
                  help=demo.help.values[previous_index(demo.help.stamps, grid)].astype(bool),
                  gaze=gaze, range_max=float(demo.range_max), intended=intended,
                  weight=None if demo.weight is None
                  else demo.weight.values[previous_index(demo.weight.stamps, grid)].astype(np.float32))


def _take(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``values[index]``, without the copy when ``index`` takes every sample in order (a scan per frame)."""
    if len(index) == len(values) and (len(index) == 0 or (index[0] == 0 and np.all(np.diff(index) == 1))):
        return values
    return values[index]


def _is_merged_layout(s: ScannerSpec) -> bool:
    """A 720-channel full circle at base_link's origin from straight ahead: already merged. LaserScan angles
    are float32, hence the tolerance."""
    return (s.n_beams == N_CHANNELS and abs(s.angle_increment * N_CHANNELS - 2 * math.pi) < 1e-5
            and s.x == 0.0 and s.y == 0.0 and s.yaw == 0.0 and abs(s.angle_min) < 1e-6)
