"""Demonstration campaigns: courses × (tracks or random goal sequences) × drivers × assistants × laps, each
lap recorded as a bag, with a manifest of what was run.

Laps of one (course, goals, driver, assistant) cell drive side by side in one batched run; each then becomes a
bag ``OUT/<course>/<goals>/<driver>-<assistant>/lap-N``. Random goal sequences follow the thesis' data
collection (§4.2.1): the driver drives to randomly drawn goals, one after another, for ``random_goals`` goals.
``OUT/manifest.json`` lists every bag with its seeds and the versions of everything that made it; it is
rewritten after every bag, so an interrupted campaign can be resumed by running it again.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from lad import __version__
from lad.agents.disabilities import driver_label
from lad.core.errors import ConfigError, DatasetError, InputError

MANIFEST = "manifest.json"


@dataclass(frozen=True, kw_only=True)
class Campaign:
    """What to record.

    Args:
        courses: built-in course names or course YAML files.
        tracks: track ids driven on every course (ignored when ``random_goals`` is set).
        random_goals: drive this many random goals per lap instead of the tracks (0: use the tracks).
        sequences: random goal sequences per course (each with its own draw).
        drivers: ``optimal``, disability names or disability files (``*.yaml``; bags go under the file's stem).
        assistants: ``none`` | ``simulated`` | ``remote``.
        help_policy: when the driver asks for help (``always``, ``never``, ``threshold``).
        laps: laps per cell, driven side by side.
        wheelchair: preset name or spec YAML.
        seed: the campaign's seed; each cell's seed is derived from it and its position in the grid.
        max_lap_time: [s] a lap is cut off after this.
    """

    courses: tuple[str, ...] = ("train-corridor",)
    tracks: tuple[int, ...] = (1,)
    random_goals: int = 0
    sequences: int = 1
    drivers: tuple[str, ...] = ("driver-3",)
    assistants: tuple[str, ...] = ("simulated",)
    help_policy: str = "threshold"
    laps: int = 1
    wheelchair: str = "arta"
    seed: int = 0
    max_lap_time: float = 600.0

    def __post_init__(self) -> None:
        for name in ("courses", "drivers", "assistants"):
            if not getattr(self, name):
                raise ConfigError("Campaign", name, getattr(self, name), "at least one name")
        if self.laps < 1:
            raise ConfigError("Campaign", "laps", self.laps, "a positive number of laps")
        if self.random_goals < 0 or self.random_goals == 1:
            raise ConfigError("Campaign", "random_goals", self.random_goals, "0 (tracks) or at least 2 goals")
        if not self.random_goals and not self.tracks:
            raise ConfigError("Campaign", "tracks", self.tracks, "at least one track, or random_goals >= 2")


@dataclass(frozen=True)
class Cell:
    """One batched run of a campaign."""

    course: str
    goals_name: str  # "track-1" or "random-1"
    goals: tuple[int, ...]
    driver: str
    assistant: str
    seed: int
    bags: tuple[str, ...] = field(default=())


def versions() -> dict[str, str]:
    """Versions of lad, Python and the libraries that shape a recording."""
    out = {"lad": __version__, "python": platform.python_version()}
    for package in ("numpy", "numba", "rosbags", "scipy"):
        try:
            out[package] = version(package)
        except PackageNotFoundError:
            out[package] = "absent"
    return out


def plan_cells(campaign: Campaign) -> list[Cell]:
    """Every run of the campaign, in order, with its goals and seed."""
    from lad.world.catalogue import get_course

    cells = []
    for c, name in enumerate(campaign.courses):
        course = get_course(name)
        if campaign.random_goals:
            goal_lists = []
            for s in range(campaign.sequences):
                rng = np.random.default_rng([campaign.seed, c, s, 7])
                goal_lists.append((f"random-{s + 1}", course.random_goal_sequence(rng, campaign.random_goals)))
        else:
            for t in campaign.tracks:
                if t not in course.tracks:
                    raise InputError(course.source_name, "tracks", t, f"one of the tracks {sorted(course.tracks)}")
            goal_lists = [(f"track-{t}", course.tracks[t]) for t in campaign.tracks]
        for goals_name, goals in goal_lists:
            for driver in campaign.drivers:
                for assistant in campaign.assistants:
                    seed = int(np.random.default_rng([campaign.seed, len(cells)]).integers(2**31))
                    cells.append(Cell(course.name, goals_name, tuple(goals), driver, assistant, seed))
    return cells


def _write_manifest(path: Path, manifest: dict) -> None:
    """Replace ``path`` atomically: a reader (or a crash) sees the old manifest or the new one, never half.

    Raises:
        DatasetError: the file system refused (a full disk): the previous manifest stays as it was.
    """
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError as error:
        tmp.unlink(missing_ok=True)
        cause = os.strerror(error.errno) if error.errno else str(error)
        raise DatasetError(path, f"cannot be written ({cause})",
                           "free space on that disk, then run the same command again: the bags it lists are kept"
                           ) from None


def _previous_manifest(out: Path, campaign: Campaign, resume: bool) -> dict | None:
    """The manifest of an earlier run of the same campaign in ``out`` to resume, or None to start afresh."""
    path = out / MANIFEST
    if not path.exists():
        return None
    if not resume:
        raise DatasetError(out, "holds a campaign already (manifest.json)", "choose a new --out, or --resume")
    try:
        previous = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise DatasetError(path, f"is unreadable ({error})", "choose a new --out") from None
    if previous.get("campaign") != json.loads(json.dumps(asdict(campaign))):
        raise DatasetError(out, "holds a different campaign (manifest.json)",
                           "choose a new --out, or repeat that campaign's options to resume it")
    return previous


def run_campaign(campaign: Campaign, out: str | Path, *, record: bool = True, resume: bool = True,
                 progress: Callable[[int, int], None] | None = None, command: Sequence[str] = (),
                 lap_progress: Callable[[int, int], None] | None = None) -> Path:
    """Drive every cell, record each lap as a bag under ``out``, keep ``out/manifest.json`` up to date; returns it.

    The manifest is rewritten (atomically) after every finished bag, with ``"complete": false`` until the
    last one, so an interrupted campaign leaves a manifest of the bags that are whole. Running the same campaign
    into the same ``out`` again (``resume``, the default) skips those bags: a cell with some laps missing is
    driven again with its seed (the same laps) and only the missing laps are recorded, over any partial bag
    an interruption left. ``record=False`` drives the same laps without writing bags (to measure what recording
    costs) and writes the manifest once at the end.

    ``progress(cells_done, cells)`` is called after each cell; ``lap_progress(laps_done, laps)`` counts laps over
    the whole campaign as they are driven (a cell's laps drive side by side: within a cell it counts the goals
    its wheelchairs reached, in whole laps' worth, so it never decreases and ends at ``cells × laps``).

    Raises:
        DatasetError: ``out`` holds a different campaign, or any campaign when ``resume`` is off.
    """
    from lad.agents.help_policy import HelpPolicy
    from lad.data.bag_writer import RecordingStoppedError, record_lap
    from lad.sim.spec_yaml import get_spec
    from lad.triad.loop import Seat, Triad, TriadConfig
    from lad.world.catalogue import get_course

    out = Path(out)
    previous = _previous_manifest(out, campaign, resume) if record else None
    if not record and (out / MANIFEST).exists():
        raise DatasetError(out, "holds a campaign already (manifest.json)", "choose a new --out")
    spec = get_spec(campaign.wheelchair)
    cells = plan_cells(campaign)
    config = TriadConfig(max_lap_time=campaign.max_lap_time)
    done = {e["bag"]: e for e in (previous or {}).get("bags", []) if e.get("bag")}
    started = time.time()
    manifest = {"campaign": asdict(campaign), "versions": versions(), "command": list(command) or sys.argv,
                "started": (previous or {}).get("started") or time.strftime("%Y-%m-%dT%H:%M:%S",
                                                                              time.localtime(started)),
                "complete": False, "drive_seconds": (previous or {}).get("drive_seconds", 0.0),
                "record_seconds": (previous or {}).get("record_seconds", 0.0), "bags": []}
    path = out / MANIFEST
    laps_total = len(cells) * campaign.laps

    def laps_driven(cell_index: int, goals_reached: int = 0, goals_per_lap: int = 1) -> None:
        if lap_progress is not None:
            lap_progress(cell_index * campaign.laps + min(goals_reached // goals_per_lap, campaign.laps), laps_total)

    for i, cell in enumerate(cells):
        where = out / cell.course / cell.goals_name / f"{driver_label(cell.driver)}-{cell.assistant}"
        names = [str((where / f"lap-{b + 1}").relative_to(out)) for b in range(campaign.laps)]
        if record and all(name in done for name in names):
            manifest["bags"] += [done[name] for name in names]
            if progress is not None:
                progress(i + 1, len(cells))
            laps_driven(i + 1)
            continue
        course = get_course(cell.course)
        seat = Seat(driver=cell.driver, assistant=cell.assistant, help_policy=HelpPolicy(kind=campaign.help_policy))
        make_remote = None
        if cell.assistant == "remote":
            from lad.agents.remote_assistant import remote_assistant_factory

            make_remote = remote_assistant_factory(course, spec)

        def goals_reached(reached: int, _total: int, cell_index: int = i, per_lap: int = len(cell.goals) - 1) -> None:
            laps_driven(cell_index, reached, max(1, per_lap))

        t0 = time.perf_counter()
        trace = Triad(course, spec, [seat] * campaign.laps, config, make_remote=make_remote).run_lap(
            cell.goals, seed=cell.seed, progress=None if lap_progress is None else goals_reached)
        manifest["drive_seconds"] = round(manifest["drive_seconds"] + time.perf_counter() - t0, 3)
        extra = {"lad.seed": str(cell.seed), "lad.goals": cell.goals_name, "lad.help_policy": campaign.help_policy}
        for b, name in enumerate(names):
            if record and name in done:
                manifest["bags"].append(done[name])
                continue
            t1 = time.perf_counter()
            if record:
                shutil.rmtree(out / name, ignore_errors=True)  # a partial bag of an interrupted run
                try:
                    record_lap(trace, b, out / name, spec=spec, course=course, metadata=extra)
                except RecordingStoppedError as error:
                    kept = len(manifest["bags"])
                    raise DatasetError(out / name, f"recording stopped: cannot write the bag ({error.cause})",
                                       f"free space on that disk, then run the same command again: the {kept} "
                                       "bag(s) manifest.json lists are kept and this lap is recorded again"
                                       ) from None
            manifest["record_seconds"] = round(manifest["record_seconds"] + time.perf_counter() - t1, 3)
            manifest["bags"].append(
                {"bag": name if record else None, "course": cell.course, "goals_name": cell.goals_name,
                 "goals": list(cell.goals), "driver": cell.driver, "assistant": cell.assistant,
                 "help_policy": campaign.help_policy, "lap": b + 1, "seed": cell.seed,
                 "ticks": int(trace.lap_ticks(b).sum()),
                 "finish_time": None if np.isnan(trace.finish_time[b]) else float(trace.finish_time[b])})
            if record:
                _write_manifest(path, manifest)
        if progress is not None:
            progress(i + 1, len(cells))
        laps_driven(i + 1)
    manifest["complete"] = True
    _write_manifest(path, manifest)
    return path
