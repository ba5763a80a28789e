"""Synchronisation at 10 Hz: nearest sample for scans and gaze, nearest previous sample for commands."""

from __future__ import annotations

import numpy as np

from lad.data.demonstration import Demonstration, ScanSource, Signal, merged_scanner, synchronise

MS = 1_000_000


def _demo(scan_ms, command_ms):
    scans = np.arange(len(scan_ms), dtype=np.float32)[:, None] * np.ones((1, 720), np.float32)
    stamps = np.array(command_ms, dtype=np.int64) * MS
    return Demonstration(
        source="synthetic", course="c",
        scans=(ScanSource(Signal(np.array(scan_ms, dtype=np.int64) * MS, scans), merged_scanner(0.05, 30.0)),),
        range_max=30.0, driver=Signal(stamps, np.arange(len(stamps), dtype=np.float32)[:, None].repeat(2, 1)),
        assistant=Signal(stamps, np.arange(len(stamps), dtype=np.float32)),
        help=Signal(stamps, np.arange(len(stamps)) % 2 == 1),
        gaze=Signal(np.array(scan_ms, dtype=np.int64) * MS, np.arange(len(scan_ms), dtype=np.float64)))


def test_nearest_for_scans_nearest_previous_for_commands():
    # Scans every 100 ms but 40 ms late after the first; commands at 0, 95, 190, 310 ms.
    frames = synchronise(_demo([0, 140, 240, 340], [0, 95, 190, 310]))
    np.testing.assert_allclose(frames.time, [0.0, 0.1, 0.2, 0.3])
    assert frames.scan[:, 0].tolist() == [0, 1, 2, 3]  # 100 ms -> 140 (nearer than 0), 200 -> 240, 300 -> 340
    assert frames.assistant.tolist() == [0, 1, 2, 2]  # 100 -> 95, 200 -> 190, 300 -> 190 (310 is later)
    assert frames.help.tolist() == [False, True, False, False]


def test_the_grid_starts_when_every_signal_has_started():
    frames = synchronise(_demo([0, 100, 200, 300, 400], [150, 250]))
    np.testing.assert_allclose(frames.time, [0.0, 0.1, 0.2])
    assert frames.scan[:, 0].tolist() == [1, 2, 3]  # grid at 150, 250, 350 ms: ties go to the earlier scan
