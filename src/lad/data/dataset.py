"""LAD datasets: demonstrations synchronised, preprocessed and split by physical course, on disk in the
LeRobotDataset v3 layout (readable with pyarrow or pandas alone)::

    DIR/
      meta/info.json                      fps, features (dtype, shape, names), splits, lad's preprocessing
      meta/stats.json                     per-feature mean/std/min/max/count, from the training split only
      meta/tasks.parquet                  task_index, task (the course name)
      meta/episodes/chunk-000/file-000.parquet   one row per episode (lap): split, course, length, indices
      data/chunk-000/file-000.parquet     one row per frame (10 Hz)

Frame columns: ``observation.scan`` (K,) float32 in [0, 1] (near = 1), ``observation.driver`` (2,) float32
``[linear, angular]`` stick, ``observation.gaze`` (1,) float32 [rad] (when every episode has gaze), ``action``
(1,) float32 the assistant's angular stick (the target), ``privileged.intended`` (2,) float32 the driver's
intended stick before the disability (when every episode has it: the optimal command in simulation, known only
while training — LUPI's privileged signal, never a model input), ``help`` bool, ``weight`` float32 (help : no help =
10 : 1 by default), and LeRobot's ``timestamp``, ``frame_index``, ``episode_index``, ``index``, ``task_index``.
Episodes are stored train first, then validation, then test, so each split is one range of episodes
(``info.json`` ``splits``). A model's sample for frame ``i`` is the window of frames ``i - T + 1 .. i`` of its
episode (:func:`lad.data.preprocess.window_indices`); :meth:`LadDataset.samples` builds them.

The directory is written into a temporary sibling and renamed into place, so a failed build leaves nothing.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from lad import __version__
from lad.core.errors import ConfigError, DatasetError, LadError, NotFoundError
from lad.data.demonstration import DATASET_RATE, Demonstration, Frames, synchronise
from lad.data.preprocess import PreprocessConfig, frame_features, window_indices

SPLITS = ("train", "validation", "test")
INFO_FILE = "meta/info.json"
STATS_FILE = "meta/stats.json"
DATA_FILE = "data/chunk-000/file-000.parquet"
EPISODES_FILE = "meta/episodes/chunk-000/file-000.parquet"
FEATURE_COLUMNS = {"scan": "observation.scan", "driver": "observation.driver", "gaze": "observation.gaze",
                   "intended": "privileged.intended"}
DRIVER_ONLY_NOTE = ("driver-only: recorded without an assistant, so there is no action (target) column; good for "
                    "the driver's signals (observation.scan, observation.driver, help), not for training an "
                    "assistant with lad train")
INDEX_COLUMNS = ("timestamp", "frame_index", "episode_index", "index", "task_index")


@dataclass(frozen=True, kw_only=True)
class DatasetConfig:
    """How demonstrations become a dataset.

    Args:
        preprocess: valid average, inversion and windows (shared with the runtime).
        rate: [Hz] frames per second (thesis: 10).
        help_weight: sample weight of frames where help was asked for.
        no_help_weight: sample weight of the other frames.
        gaze: ``"auto"`` (gaze when every episode has it), ``"yes"`` (required), ``"no"``.
    """

    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    rate: float = DATASET_RATE
    help_weight: float = 10.0
    no_help_weight: float = 1.0
    gaze: str = "auto"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.rate) and self.rate > 0):
            raise ConfigError("DatasetConfig", "rate", self.rate, "a positive rate [Hz]")
        for name in ("help_weight", "no_help_weight"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError("DatasetConfig", name, value, "a non-negative weight")
        if self.gaze not in ("auto", "yes", "no"):
            raise ConfigError("DatasetConfig", "gaze", self.gaze, "'auto', 'yes' or 'no'")


@dataclass(frozen=True, kw_only=True)
class SplitRule:
    """Which split each course goes to: named courses, else the built-in catalogue's roles.

    Args:
        train: courses of the training split; when given, every course must be named somewhere.
        validation: the validation course(s).
        test: the test course(s).

    With nothing named, the built-in courses take their catalogue role and any other course trains.
    """

    train: tuple[str, ...] | None = None
    validation: tuple[str, ...] = ()
    test: tuple[str, ...] = ()

    def split_of(self, course: str) -> str:
        """``train``, ``validation`` or ``test``; a course that is neither built in nor named goes to ``train``
        (nothing is held out unless asked: see :meth:`unnamed_courses`)."""
        if course in self.validation:
            return "validation"
        if course in self.test:
            return "test"
        if self.train is not None:
            if course in self.train:
                return "train"
            raise DatasetError(course, "is in none of the named splits",
                               "name it with --train, --validation or --test")
        if self.validation or self.test:
            return "train"
        from lad.world.catalogue import role_of

        try:
            return role_of(course)
        except NotFoundError:
            return "train"  # a lab's own course with no split named: see unnamed_courses


    def unnamed_courses(self, courses: Iterable[str]) -> list[str]:
        """Those of ``courses`` whose split came from no rule (not built in, no split named): they train."""
        if self.train is not None or self.validation or self.test:
            return []
        from lad.world.catalogue import role_of

        out = []
        for course in dict.fromkeys(courses):
            try:
                role_of(course)
            except NotFoundError:
                out.append(course)
        return out


@dataclass(frozen=True)
class Episode:
    """One lap, preprocessed."""

    course: str
    split: str
    source: str
    frames: Frames
    features: dict[str, np.ndarray]  # name -> (N, ...) float32
    metadata: dict[str, str]


def episode_features(frames: Frames, config: DatasetConfig, *, with_gaze: bool,
                     with_intended: bool = False) -> dict[str, np.ndarray]:
    """Per-frame features, target, help and weight of one synchronised episode (and the privileged intended
    stick with ``with_intended``)."""
    features = frame_features(frames.scan, frames.driver, frames.gaze if with_gaze else None,
                              range_max=frames.range_max, config=config.preprocess)
    if with_intended:
        features["intended"] = frames.intended.astype(np.float32).reshape(-1, 2)
    if frames.assistant is not None:
        features["action"] = frames.assistant.astype(np.float32).reshape(-1, 1)
    features["help"] = frames.help.astype(bool)
    weight = np.where(frames.help, config.help_weight, config.no_help_weight)
    if frames.weight is not None:  # a correction's round weight (0 on its context)
        weight = weight * frames.weight
    features["weight"] = weight.astype(np.float32)
    return features


def _fixed_list(values: np.ndarray) -> pa.Array:
    values = np.ascontiguousarray(values)
    width = int(np.prod(values.shape[1:])) if values.ndim > 1 else 1
    return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), width)


def _stats(values: np.ndarray) -> dict[str, list]:
    values = values.reshape(len(values), -1).astype(np.float64)
    return {"mean": values.mean(axis=0).tolist(), "std": values.std(axis=0).tolist(),
            "min": values.min(axis=0).tolist(), "max": values.max(axis=0).tolist(), "count": [len(values)]}


def build_dataset(sources: Iterable[Callable[[], Demonstration]] | Iterable[Demonstration], out: str | Path, *,
                  config: DatasetConfig | None = None, splits: SplitRule | None = None, overwrite: bool = False,
                  progress: Callable[[int], None] | None = None, robot_type: str = "wheelchair") -> Path:
    """Build a dataset at ``out`` from demonstrations (or functions that read one, e.g. from a bag, or a list of
    them, e.g. the corrections cut from one bag by :func:`lad.data.corrections.correction_segments`).

    Raises:
        DatasetError: ``out`` exists (without ``overwrite``), no training episode, mixed gaze with ``gaze="yes"``.
        BagError: a bag is unreadable or lacks a topic (nothing is left at ``out``).
    """
    config = config or DatasetConfig()
    splits = splits or SplitRule()
    out = Path(out)
    if out.exists() and not overwrite:
        raise DatasetError(out, "exists already", "choose a new --out or pass --overwrite")
    episodes: list[Episode] = []
    demos: list[tuple[Demonstration, Frames, str]] = []
    for k, item in enumerate(sources):
        try:
            got = item() if callable(item) else item
        except LadError as error:  # an empty bag (a run stopped before its first tick) has nothing to learn
            import warnings

            from lad.core.errors import BagError

            if not (isinstance(error, BagError) and str(error.problem).endswith("has no messages")):
                raise
            warnings.warn(f"skipped {error.args[0].split(';')[0]} (an empty bag)", stacklevel=2)
            if progress is not None:
                progress(k + 1)
            continue
        for demo in got if isinstance(got, (list, tuple)) else (got,):  # a source may give several episodes
            frames = synchronise(demo, config.rate)
            demos.append((demo, frames, splits.split_of(demo.course)))
        if progress is not None:
            progress(k + 1)
    if not demos:
        raise DatasetError(out, "no demonstrations to build from", "give at least one bag")
    have_gaze = [f.gaze is not None for _, f, _ in demos]
    if config.gaze == "yes" and not all(have_gaze):
        missing = next(d.source for (d, _, _), g in zip(demos, have_gaze, strict=True) if not g)
        raise DatasetError(missing, "has no gaze", "record /gaze, map it in the topic map, or use --gaze auto")
    with_gaze = config.gaze != "no" and all(have_gaze)
    with_intended = all(f.intended is not None for _, f, _ in demos)
    have_action = [f.assistant is not None for _, f, _ in demos]
    if any(have_action) and not all(have_action):
        driver_only = next(d.source for (d, _, _), a in zip(demos, have_action, strict=True) if not a)
        raise DatasetError(driver_only, "has no assistant while other bags have one",
                           "build driver-only recordings (assistant: null) into a dataset of their own")
    with_action = all(have_action)
    for demo, frames, split in demos:
        features = episode_features(frames, config, with_gaze=with_gaze, with_intended=with_intended)
        episodes.append(Episode(demo.course, split, demo.source, frames, features, demo.metadata))
    episodes.sort(key=lambda e: SPLITS.index(e.split))
    if not any(e.split == "train" for e in episodes):
        held = ", ".join(f"{c} ({s})" for c, s in dict.fromkeys((e.course, e.split) for e in episodes))
        raise DatasetError(out, f"no episode in the training split (statistics come from it): every course is "
                           f"held out: {held}", "add bags of a training course, or name one with --train")
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        _write(tmp, episodes, config, with_gaze, with_intended, with_action, robot_type)
        if out.exists():
            old = out.with_name(f".{out.name}.old-{os.getpid()}")
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old)
        else:
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp.rename(out)
    except OSError as error:
        shutil.rmtree(tmp, ignore_errors=True)
        cause = os.strerror(error.errno) if error.errno else str(error)
        raise DatasetError(out, f"cannot be written ({cause})",
                           "free space on that disk or choose another --out; nothing was left at --out") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _write(root: Path, episodes: Sequence[Episode], config: DatasetConfig, with_gaze: bool, with_intended: bool,
           with_action: bool, robot_type: str) -> None:
    (root / "data/chunk-000").mkdir(parents=True)
    (root / "meta/episodes/chunk-000").mkdir(parents=True)
    tasks = list(dict.fromkeys(e.course for e in episodes))
    names = ["scan", "driver"] + (["gaze"] if with_gaze else [])
    privileged = ["intended"] if with_intended else []
    target = ["action"] if with_action else []
    columns: dict[str, list[np.ndarray]] = {n: [] for n in [*names, *target, *privileged, "help", "weight"]}
    index_cols: dict[str, list[np.ndarray]] = {k: [] for k in ("timestamp", "frame_index", "episode_index",
                                                                "task_index")}
    rows = []
    start = 0
    for i, e in enumerate(episodes):
        n = len(e.frames)
        for name in columns:
            columns[name].append(e.features[name])
        index_cols["timestamp"].append(e.frames.time.astype(np.float32))
        index_cols["frame_index"].append(np.arange(n, dtype=np.int64))
        index_cols["episode_index"].append(np.full(n, i, dtype=np.int64))
        index_cols["task_index"].append(np.full(n, tasks.index(e.course), dtype=np.int64))
        rows.append({"episode_index": i, "tasks": [e.course], "length": n, "split": e.split, "course": e.course,
                     "source": e.source, "driver": e.metadata.get("lad.driver", ""),
                     "assistant": e.metadata.get("lad.assistant", ""),
                     "round": int(e.metadata.get("lad.round", 0)),
                     "help_fraction": float(e.features["help"].mean()) if n else 0.0,
                     "data/chunk_index": 0, "data/file_index": 0, "dataset_from_index": start,
                     "dataset_to_index": start + n, "meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0})
        start += n
    total = start
    arrays = {name: np.concatenate(parts) for name, parts in columns.items()}
    table = {FEATURE_COLUMNS.get(name, name): (_fixed_list(arrays[name]) if name not in ("help", "weight")
                                                else pa.array(arrays[name])) for name in arrays}
    for name, parts in index_cols.items():
        table[name] = pa.array(np.concatenate(parts))
    table["index"] = pa.array(np.arange(total, dtype=np.int64))
    # Dictionary encoding and statistics only where they pay: on the float columns they cost most of the write
    # time and save little on real data.
    pq.write_table(pa.table(table), root / DATA_FILE, use_dictionary=["episode_index", "task_index"],
                   write_statistics=list(INDEX_COLUMNS))
    pq.write_table(pa.Table.from_pylist(rows), root / EPISODES_FILE)
    pq.write_table(pa.table({"task_index": pa.array(np.arange(len(tasks), dtype=np.int64)),
                             "task": pa.array(tasks)}), root / "meta/tasks.parquet")
    train = np.concatenate([np.full(len(e.frames), e.split == "train") for e in episodes])
    stats = {FEATURE_COLUMNS.get(name, name): _stats(arrays[name][train])
             for name in [*names, *target, *privileged, "weight"]}
    K = config.preprocess.n_channels
    features = {
        "observation.scan": {"dtype": "float32", "shape": [K], "names": [f"group_{j}" for j in range(K)]},
        "observation.driver": {"dtype": "float32", "shape": [2], "names": ["linear", "angular"]},
        **({"observation.gaze": {"dtype": "float32", "shape": [1], "names": ["yaw"]}} if with_gaze else {}),
        **({"action": {"dtype": "float32", "shape": [1], "names": ["angular"]}} if with_action else {}),
        **({"privileged.intended": {"dtype": "float32", "shape": [2], "names": ["linear", "angular"]}}
           if with_intended else {}),
        "help": {"dtype": "bool", "shape": [1], "names": None},
        "weight": {"dtype": "float32", "shape": [1], "names": None},
        "timestamp": {"dtype": "float32", "shape": [1], "names": None},
        "frame_index": {"dtype": "int64", "shape": [1], "names": None},
        "episode_index": {"dtype": "int64", "shape": [1], "names": None},
        "index": {"dtype": "int64", "shape": [1], "names": None},
        "task_index": {"dtype": "int64", "shape": [1], "names": None},
    }
    split_ranges, first = {}, 0
    for split in SPLITS:
        count = sum(e.split == split for e in episodes)
        if count:
            split_ranges[split] = f"{first}:{first + count}"
        first += count
    info = {"codebase_version": "v3.0", "robot_type": robot_type, "total_episodes": len(episodes),
            "total_frames": total, "total_tasks": len(tasks), "chunks_size": 1000, "data_files_size_in_mb": 100,
            "video_files_size_in_mb": 200, "fps": config.rate, "splits": split_ranges,
            "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet", "video_path": None,
            "features": features,
            "lad": {"version": __version__, "window": config.preprocess.window,
                    "preprocess": asdict(config.preprocess), "help_weight": config.help_weight,
                    "no_help_weight": config.no_help_weight, "gaze": with_gaze,
                    "range_max": sorted({float(e.frames.range_max) for e in episodes}),
                    "scan": "valid average of 720 channels, inverted and normalised: near obstacles 1, none 0",
                    "target": "action: the assistant's angular stick in [-1, 1]" if with_action else None,
                    "assistant": with_action,
                    **({} if with_action else {"note": DRIVER_ONLY_NOTE}),
                    "privileged": ["privileged.intended"] if with_intended else []}}
    (root / "meta/info.json").write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
    (root / "meta/stats.json").write_text(json.dumps(stats, indent=2) + "\n", encoding="utf-8")


def _first_line(error: BaseException) -> str:
    text = str(error).strip()
    return (text.splitlines()[0] if text else type(error).__name__)[:200]


class LadDataset:
    """A dataset directory, read with pyarrow.

    Example:
        >>> ds = LadDataset("out/dataset")  # doctest: +SKIP
        >>> batch = ds.samples("train")  # {"observation.scan": (N, 20, 72), ..., "action": (N, 1)}
    """

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if not (self.root / INFO_FILE).is_file():
            raise DatasetError(self.root, f"is not a LAD dataset (no {INFO_FILE})",
                               "build one with `lad dataset build`")
        missing = [name for name in (STATS_FILE, EPISODES_FILE, DATA_FILE) if not (self.root / name).is_file()]
        if missing:
            raise DatasetError(self.root, f"is incomplete: {', '.join(missing)} is missing",
                               "build it again with `lad dataset build` (or restore the file)")
        try:
            self.info = json.loads((self.root / INFO_FILE).read_text(encoding="utf-8"))
            self.stats = json.loads((self.root / STATS_FILE).read_text(encoding="utf-8"))
            self.episodes = pq.read_table(self.root / EPISODES_FILE).to_pylist()
            self._table = pq.read_table(self.root / DATA_FILE)
        except (json.JSONDecodeError, pa.ArrowException, OSError) as error:
            raise DatasetError(self.root, f"is damaged ({_first_line(error)})",
                               "build it again with `lad dataset build`") from None

    @property
    def has_action(self) -> bool:
        """Whether the dataset has the assistant's target (``False``: a driver-only dataset)."""
        return "action" in self._table.column_names

    @property
    def window(self) -> int:
        """T, frames per sample."""
        return int(self.info["lad"]["window"])

    def column(self, name: str) -> np.ndarray:
        """A frame column as ``(N, ...)`` numpy (fixed-size lists become 2-D)."""
        column = self._table.column(name).combine_chunks()
        if pa.types.is_fixed_size_list(column.type):
            return column.flatten().to_numpy(zero_copy_only=False).reshape(len(column), column.type.list_size)
        return column.to_numpy(zero_copy_only=False)

    def episode_indices(self, split: str | None = None) -> list[int]:
        """Episodes of a split (all when ``None``)."""
        if split is not None and split not in SPLITS:
            raise LadError(f"unknown split {split!r}; known: {', '.join(SPLITS)}")
        return [e["episode_index"] for e in self.episodes if split is None or e["split"] == split]

    def frames(self, split: str | None = None) -> dict[str, np.ndarray]:
        """Every column of the frames of a split."""
        rows = np.concatenate([np.arange(self.episodes[i]["dataset_from_index"], self.episodes[i]["dataset_to_index"])
                               for i in self.episode_indices(split)] or [np.zeros(0, np.int64)])
        return {name: self.column(name)[rows] for name in self._table.column_names}

    def samples(self, split: str | None = None) -> dict[str, np.ndarray]:
        """Model samples of a split: observation windows ``(N, T, ...)`` and ``action``, ``help``, ``weight``."""
        index = [self.episodes[i]["dataset_from_index"] + window_indices(self.episodes[i]["length"], self.window)
                 for i in self.episode_indices(split)]
        windows = np.concatenate(index) if index else np.zeros((0, self.window), np.int64)
        last = windows[:, -1]
        out = {}
        for name in self._table.column_names:
            values = self.column(name)
            out[name] = values[windows] if name.startswith("observation.") else values[last]
        return out
