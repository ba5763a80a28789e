"""Live laser scans into lad's 720-channel merged scan: the scanners' mounts from transforms, one scan per
scanner, merged by :func:`lad.data.scan_merge.merge_scans` — the function bag import uses, so a live node
and a dataset built from its bag see the same scan.

Free of rospy: a ROS wrapper hands in plain values (ranges, the ``LaserScan`` header's fields, transforms as
``(parent, child, x, y, yaw)``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from lad.core.errors import InputError
from lad.data.messages import BASE_FRAME
from lad.data.scan_merge import merge_scans, mount_in_base, scanner_of
from lad.data.topic_map import ScanTopic
from lad.sim.scanner import ScannerSpec

N_CHANNELS = 720


@dataclass(frozen=True)
class LaserScanValues:
    """The fields of one ``sensor_msgs/LaserScan`` lad uses (angles [rad], ranges [m])."""

    frame: str
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray  # (n_beams,) float32
    stamp: float = math.nan  # [s] the header's stamp (sensor time)


class ScanSet:
    """The latest scan of every scanner a topic map names, merged once each has delivered a new one.

    Args:
        topics: the topic map's ``scans``.
        mounts: the topic map's ``mounts`` (frame -> ``[x, y, yaw]``), used before any transform.

    A *set* is complete when every topic has a scan newer than the last merge; :meth:`add` then returns the
    merged scan ``(720,)``. Scans whose frame no transform reaches yet are held back (``missing_mounts``).
    """

    def __init__(self, topics: Iterable[ScanTopic], mounts: Mapping[str, tuple[float, float, float]] | None = None):
        self.topics = {t.topic: t for t in topics}
        if not self.topics:
            raise InputError("topic map", "scans", [], "at least one LaserScan topic")
        self.mounts = dict(mounts or {})
        self.transforms: dict[str, tuple[str, float, float, float]] = {}
        self._latest: dict[str, tuple[float, LaserScanValues]] = {}  # topic -> (arrival [s], scan)
        self._fresh: set[str] = set()
        self._scanners: dict[str, tuple[ScannerSpec, bool]] = {}
        self.missing_mounts: set[str] = set()

    def add_transforms(self, transforms: Iterable[tuple[str, str, float, float, float]]) -> None:
        """``(parent, child, x, y, yaw)`` transforms (``/tf_static``, or ``/tf`` for mounts that move)."""
        for parent, child, x, y, yaw in transforms:
            if child != BASE_FRAME:
                self.transforms[child] = (parent, float(x), float(y), float(yaw))
        self._scanners = {}  # resolved again with the new transforms

    def add(self, topic: str, scan: LaserScanValues, now: float) -> np.ndarray | None:
        """One scan of ``topic`` arriving at ``now`` [s]; the merged scan ``(720,)`` [m] when the set is
        complete, else ``None``."""
        if topic not in self.topics:
            return None
        frame = self.topics[topic].frame or scan.frame or BASE_FRAME
        if frame != scan.frame:
            scan = LaserScanValues(frame, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max,
                                   scan.ranges, scan.stamp)
        self._latest[topic] = (now, scan)
        self._fresh.add(topic)
        if len(self._fresh) < len(self.topics):
            return None
        merged = self.merge()
        if merged is not None:
            self._fresh.clear()
        return merged

    def merge(self) -> np.ndarray | None:
        """The latest scans merged, ``(720,)`` float32 [m]; ``None`` until every scanner has a scan and a mount."""
        ranges, scanners = [], []
        self.missing_mounts = set()
        for topic in self.topics:
            if topic not in self._latest:
                return None
            scan = self._latest[topic][1]
            key = f"{scan.frame}/{len(scan.ranges)}/{scan.angle_min}/{scan.angle_increment}"
            if key not in self._scanners:
                mount = (0.0, 0.0, 0.0) if scan.frame == BASE_FRAME else mount_in_base(
                    scan.frame, self.transforms, self.mounts)
                if mount is None:
                    self.missing_mounts.add(scan.frame)
                    continue
                self._scanners[key] = scanner_of(scan.frame, scan, mount)
            scanner, reverse = self._scanners[key]
            values = np.asarray(scan.ranges, dtype=np.float32)
            ranges.append((values[::-1] if reverse else values)[None])
            scanners.append(scanner)
        if self.missing_mounts:
            return None
        return merge_scans(ranges, scanners, N_CHANNELS)[0]

    def newest_stamp(self) -> float:
        """[s] the newest header stamp among the scanners' latest scans (``nan`` when they have none)."""
        stamps = [scan.stamp for _, scan in self._latest.values()]
        return max(stamps) if stamps else math.nan

    def oldest_arrival(self) -> float:
        """[s] the arrival of the oldest of the scanners' latest scans (``-inf`` until each has one)."""
        if len(self._latest) < len(self.topics):
            return -math.inf
        return min(arrival for arrival, _ in self._latest.values())
