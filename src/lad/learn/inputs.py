"""What a model learns from: the samples of a LAD dataset, checked before any training starts.

A dataset (:class:`lad.data.dataset.LadDataset`) stores frames; a sample is the window of the ``T`` frames up to
one frame of an episode (:func:`lad.data.preprocess.window_indices`). :class:`SplitData` keeps the frames of a
split and the window indices, and gathers windows batch by batch, so a 20-frame window costs no memory until a
batch needs it.

:func:`load_training_data` raises :class:`lad.core.errors.DatasetError` with the dataset's path, the feature and
what is wrong — a missing feature, a wrong shape, a NaN or infinite value, an empty split — before a model
sees a single sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from lad.core.errors import DatasetError
from lad.data.dataset import DATA_FILE, LadDataset
from lad.data.preprocess import window_indices

SCAN, DRIVER, ACTION, WEIGHT, HELP = "observation.scan", "observation.driver", "action", "weight", "help"
REQUIRED = (SCAN, DRIVER, ACTION, WEIGHT, HELP)
PRIVILEGED = "privileged.intended"  # the optimal stick beside the target (simulated laps), never a model input


@dataclass(frozen=True)
class SplitData:
    """The frames of one split and its samples' windows.

    Attributes:
        scan: ``(F, K)`` float32 frames' reduced, inverted scans in [0, 1].
        driver: ``(F, 2)`` float32 frames' driver stick ``[linear, angular]``.
        target: ``(F,)`` float32 the assistant's angular stick.
        weight: ``(F,)`` float32 sample weights (help : no help = 10 : 1 by default).
        help: ``(F,)`` bool, help asked for.
        course: ``(F,)`` the course of each frame's episode.
        episode: ``(F,)`` int64 the episode index of each frame.
        windows: ``(N, T)`` int64 frame rows of each sample's window (last column: the sample's own frame).
        optimal: ``(F,)`` float32 the optimal angular stick (the dataset's ``privileged.intended``), or None:
            what an imperfect demonstrator's target and a model are scored against, never an input.
    """

    scan: np.ndarray
    driver: np.ndarray
    target: np.ndarray
    weight: np.ndarray
    help: np.ndarray
    course: np.ndarray
    episode: np.ndarray
    windows: np.ndarray
    optimal: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.windows)

    @property
    def last(self) -> np.ndarray:
        """``(N,)`` each sample's own frame row."""
        return self.windows[:, -1]

    def batch(self, samples: np.ndarray) -> dict[str, np.ndarray]:
        """Samples ``samples (B,)`` as ``scan (B, T, K)``, ``driver (B, T, 2)``, ``target``, ``weight (B,)``."""
        rows = self.windows[samples]
        last = rows[:, -1]
        return {"scan": self.scan[rows], "driver": self.driver[rows], "target": self.target[last],
                "weight": self.weight[last], "help": self.help[last]}

    def courses(self) -> list[str]:
        """The courses of the split, in order of appearance."""
        return list(dict.fromkeys(self.course[self.last].tolist()))

    def of_course(self, course: str) -> np.ndarray:
        """Sample indices of one course."""
        return np.flatnonzero(self.course[self.last] == course)


@dataclass(frozen=True)
class TrainingData:
    """A dataset's splits, checked: what training, early stopping and scoring read."""

    root: Path
    window: int  # T
    channels: int  # K
    range_max: float  # [m] the scan's nominal maximum range (for the runtime preprocessing)
    preprocess: dict  # the dataset's PreprocessConfig as a dict
    splits: dict[str, SplitData]

    def split(self, name: str) -> SplitData:
        """A split by name (``train``, ``validation``, ``test``); a clear error if the dataset has none."""
        if name not in self.splits:
            raise DatasetError(self.root, f"has no {name} split (its splits: {', '.join(self.splits) or 'none'})",
                               f"build it with a {name} course, e.g. `lad dataset build ... --{name} COURSE`")
        return self.splits[name]


def _check_column(root: Path, name: str, values: np.ndarray, width: int | None) -> np.ndarray:
    if width is not None and (values.ndim != 2 or values.shape[1] != width):
        raise DatasetError(root, f"feature {name!r} has shape {tuple(values.shape[1:])} per frame, expected "
                           f"({width},)", "build the dataset again with `lad dataset build`")
    if values.dtype.kind == "f" and not np.isfinite(values).all():
        bad = int((~np.isfinite(values)).reshape(len(values), -1).any(axis=1).sum())
        raise DatasetError(root, f"feature {name!r} has NaN or infinite values in {bad} frame(s)",
                           "rebuild from clean bags, or drop the frames with those values")
    return values


def load_training_data(root: str | Path, *, need: tuple[str, ...] = ("train", "validation")) -> TrainingData:
    """Read and check a dataset for training.

    Args:
        root: the dataset directory.
        need: splits that must exist and hold at least one sample (``train`` and ``validation`` for early
            stopping).

    Raises:
        DatasetError: not a dataset, a required feature missing, a wrong shape, NaN or inf in a feature,
            negative weights, or an empty required split.
    """
    ds = LadDataset(root)
    root = ds.root
    columns = set(pq.read_schema(root / DATA_FILE).names)
    missing = [name for name in REQUIRED if name not in columns]
    if missing:
        raise DatasetError(root, f"lacks the feature(s) {', '.join(missing)} a model learns from",
                           "build it with `lad dataset build` (it writes observation.scan, observation.driver, "
                           "action, weight and help)")
    declared = ds.info.get("features", {})
    channels = int(declared.get(SCAN, {}).get("shape", [0])[0])
    if channels < 1:
        raise DatasetError(root, "declares no scan width in meta/info.json", "build it again with `lad dataset build`")
    scan = _check_column(root, SCAN, ds.column(SCAN).astype(np.float32), channels)
    driver = _check_column(root, DRIVER, ds.column(DRIVER).astype(np.float32), 2)
    target = _check_column(root, ACTION, ds.column(ACTION).astype(np.float32), 1)[:, 0]
    weight = _check_column(root, WEIGHT, ds.column(WEIGHT).astype(np.float32).reshape(-1), None)
    if (weight < 0).any():
        raise DatasetError(root, f"feature 'weight' has {int((weight < 0).sum())} negative value(s)",
                           "sample weights must be >= 0")
    help_flag = ds.column(HELP).astype(bool).reshape(-1)
    optimal = None
    if PRIVILEGED in columns:
        optimal = _check_column(root, PRIVILEGED, ds.column(PRIVILEGED).astype(np.float32), 2)[:, 1]
    T = ds.window
    course = np.empty(len(scan), dtype=object)
    episode = np.empty(len(scan), dtype=np.int64)
    splits: dict[str, SplitData] = {}
    for name in ("train", "validation", "test"):
        windows = []
        for i in ds.episode_indices(name):
            e = ds.episodes[i]
            start, stop = e["dataset_from_index"], e["dataset_to_index"]
            course[start:stop], episode[start:stop] = e["course"], i
            windows.append(start + window_indices(stop - start, T))
        if windows:
            splits[name] = SplitData(scan, driver, target, weight, help_flag, course, episode,
                                     np.concatenate(windows).astype(np.int64), optimal)
    for name in need:
        if name not in splits or len(splits[name]) == 0:
            raise DatasetError(root, f"the {name} split is empty",
                               f"build the dataset with episodes of a {name} course "
                               f"(`lad dataset build ... --{name} COURSE`)")
    if "train" in splits and float(splits["train"].weight[splits["train"].last].sum()) <= 0:
        raise DatasetError(root, "every training sample has weight 0", "rebuild with positive --help-weight")
    lad_info = ds.info.get("lad", {})
    range_max = lad_info.get("range_max") or [30.0]
    return TrainingData(root=root, window=T, channels=channels, range_max=float(max(range_max)),
                        preprocess=dict(lad_info.get("preprocess", {})), splits=splits)


def weighted_mse(prediction: np.ndarray, target: np.ndarray, weight: np.ndarray) -> float:
    """``sum(w (p - y)^2) / sum(w)``; nan for no weight."""
    total = float(np.sum(weight))
    return float(np.sum(weight * (prediction - target) ** 2) / total) if total > 0 else float("nan")


def help_mse(prediction: np.ndarray, target: np.ndarray, help_flag: np.ndarray) -> float:
    """MSE over the samples where help was asked for (the thesis' predictive score); nan if none."""
    if not help_flag.any():
        return float("nan")
    return float(np.mean((prediction[help_flag] - target[help_flag]) ** 2))
