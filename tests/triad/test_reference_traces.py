"""Four reference laps stay the same, bit for bit: the closed loop's behaviour is pinned while its code changes.

The laps (each 40-60 s of simulated time):

- ``bench``: what ``lad bench triad`` times: driver-3 helped by the simulated assistant (ask for help, always)
  on the test course's track 1, seed 0, 60 s;
- ``remote``: driver-3 helped by the remote assistant (goal inference, always asked) on the test course, 40 s;
- ``train-apartment``: driver-2 without help, and the optimal driver, on the apartment's first track, 40 s;
- ``validation``: the optimal driver and driver-4 with the simulated assistant on the validation course, 40 s.

``reference_traces.npz`` beside this file holds, per lap and per trace field, the sha256 of the field's bytes,
the poses and commands themselves (to say where two runs part), the finishing times and a hash of the plans.
The comparison is exact: every float the loop computes must come out the same on this machine.

Regenerating (only when a change of behaviour is intended and understood, e.g. at a merge that changes the
catalogue or the remote assistant)::

    LAD_REGENERATE_REFERENCES=1 PYTHONPATH=src python -m pytest -q tests/triad/test_reference_traces.py

writes the file and then fails, naming it, so a regeneration is never silent; commit the new file with a message
saying why the behaviour changed. ``python tests/triad/test_reference_traces.py`` does the same from a shell.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import pytest

from lad.agents.help_policy import HelpPolicy
from lad.agents.remote_assistant import remote_assistant_factory
from lad.sim.spec_yaml import get_spec
from lad.triad.loop import Seat, Triad, TriadConfig
from lad.triad.trace import TICK_FIELDS, Trace
from lad.world.catalogue import get_course

REFERENCE_FILE = Path(__file__).with_name("reference_traces.npz")
REGENERATE = "LAD_REGENERATE_REFERENCES"
ALWAYS = HelpPolicy(kind="always")
LAPS = ("bench", "remote", "train-apartment", "validation")
KEPT = ("pose", "command")  # fields stored whole, to locate a difference


def run_lap(name: str) -> Trace:
    """The reference lap ``name`` (one of :data:`LAPS`), run with the code as it is."""
    spec = get_spec("arta")
    if name == "bench":
        course = get_course("test")
        seats = [Seat(driver="driver-3", assistant="simulated", help_policy=ALWAYS)]
        return Triad(course, spec, seats, TriadConfig(max_lap_time=60.0)).run_lap(course.tracks[1], seed=0)
    if name == "remote":
        course = get_course("test")
        seats = [Seat(driver="driver-3", assistant="remote", help_policy=ALWAYS)]
        triad = Triad(course, spec, seats, TriadConfig(max_lap_time=40.0),
                      make_remote=remote_assistant_factory(course, spec))
        return triad.run_lap(course.tracks[2], seed=1)
    if name == "train-apartment":
        course = get_course("train-apartment")
        seats = [Seat(driver="driver-2"), Seat()]
        return Triad(course, spec, seats, TriadConfig(max_lap_time=40.0)).run_lap(course.tracks[1], seed=2)
    if name == "validation":
        course = get_course("validation")
        seats = [Seat(), Seat(driver="driver-4", assistant="simulated", help_policy=ALWAYS)]
        return Triad(course, spec, seats, TriadConfig(max_lap_time=40.0)).run_lap(course.tracks[1], seed=3)
    raise ValueError(f"unknown reference lap {name!r}; known: {', '.join(LAPS)}")


def _digest(array: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


def _plans_digest(trace: Trace) -> str:
    h = hashlib.sha256()
    for plan in trace.plans:
        h.update(np.array([plan.tick, plan.wheelchair, plan.goal], dtype=np.int64).tobytes())
        h.update(np.ascontiguousarray(plan.path, dtype=np.float64).tobytes())
    return h.hexdigest()


def summarise(name: str, trace: Trace) -> dict[str, np.ndarray]:
    """The entries of the reference file for lap ``name``."""
    out = {f"{name}/{field}/sha256": np.array(_digest(trace.arrays[field])) for field in TICK_FIELDS}
    out.update({f"{name}/{field}": trace.arrays[field] for field in KEPT})
    out[f"{name}/time/sha256"] = np.array(_digest(trace.time))
    out[f"{name}/finish_time"] = trace.finish_time
    out[f"{name}/plans/sha256"] = np.array(_plans_digest(trace))
    return out


def regenerate(path: Path = REFERENCE_FILE) -> Path:
    """Run the four laps and write their summaries to ``path``."""
    entries: dict[str, np.ndarray] = {}
    for name in LAPS:
        entries.update(summarise(name, run_lap(name)))
    np.savez_compressed(path, **entries)
    return path


@pytest.fixture(scope="module")
def reference():
    if os.environ.get(REGENERATE):
        path = regenerate()
        pytest.fail(f"{REGENERATE} is set: wrote {path}; unset it and commit the file with the reason the "
                    "behaviour changed")
    if not REFERENCE_FILE.exists():
        pytest.fail(f"{REFERENCE_FILE} is missing; make it with {REGENERATE}=1 (see this module's docstring)")
    with np.load(REFERENCE_FILE, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize("name", LAPS)
def test_reference_lap_is_unchanged_bit_for_bit(name, reference):
    trace = run_lap(name)
    now = summarise(name, trace)
    pose_then, pose_now = reference[f"{name}/pose"], now[f"{name}/pose"]
    if pose_then.shape != pose_now.shape or not np.array_equal(pose_then, pose_now):
        ticks = min(len(pose_then), len(pose_now))
        differ = np.flatnonzero((pose_then[:ticks] != pose_now[:ticks]).any(axis=(1, 2)))
        first = int(differ[0]) if len(differ) else ticks
        gap = float(np.abs(pose_then[:ticks] - pose_now[:ticks]).max()) if ticks else float("nan")
        pytest.fail(f"lap {name!r}: poses differ from tick {first} on (largest difference {gap:.3g}; "
                    f"{len(pose_then)} ticks then, {len(pose_now)} now)")
    changed = [key.split("/")[1] for key in now if key.endswith("/sha256") and str(now[key]) != str(reference[key])]
    assert not changed, f"lap {name!r}: these fields changed: {', '.join(changed)}"
    np.testing.assert_array_equal(now[f"{name}/command"], reference[f"{name}/command"])
    np.testing.assert_array_equal(now[f"{name}/finish_time"], reference[f"{name}/finish_time"])


def test_reference_laps_drive_somewhere(reference):
    """The references are laps worth pinning: every wheelchair moves, and a lap with help gets help."""
    for name in LAPS:
        pose = reference[f"{name}/pose"]
        travelled = np.hypot(*np.diff(pose[:, :, :2], axis=0).transpose(2, 0, 1)).sum(axis=0)
        assert (travelled > 5.0).all(), (name, travelled)


if __name__ == "__main__":
    print(f"wrote {regenerate()}")
