"""Corrections: the stretches of a recorded lap where the demonstrator took over from a model, as
demonstrations of their own (interactive imitation; :mod:`lad.triad.overseer` decides the takeovers).

A correction round records whole laps as bags (the assistant's stick in them is the demonstrator's during a
takeover) and, beside the bags, ``corrections.json``::

    {"format": 1, "round": 2, "weight": 1.0, "context": 1.9,
     "bags": {"<bag directory name>": [[start, end], ...]}}      # takeover spans [s] from the lap's first tick

:func:`correction_segments` cuts a bag's demonstration into one demonstration per span: the span itself, with
``weight`` on its samples, and ``context`` seconds before it (a window's history: a model's sample is the last
``T`` frames) at weight 0, so the dataset learns only the demonstrator's takeovers, each frame with its real
history. The round goes into the metadata (``lad.round``), hence into the dataset's episode table (``round``).
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from lad.core.errors import ConfigError, DatasetError
from lad.data.demonstration import Demonstration, ScanSource, Signal

CORRECTIONS_FILE = "corrections.json"
FORMAT = 1
CONTEXT = 1.9  # [s] history kept before a correction: a GLAD window of 20 frames at 10 Hz, less one tick


def takeover_spans(takeover: np.ndarray, time: np.ndarray) -> list[list[float]]:
    """``[[start, end], ...]`` [s] of the runs of True in ``takeover (N,)``, times from ``time (N,)`` [s]
    (``end`` is the last tick of the run)."""
    takeover = np.asarray(takeover, dtype=bool)
    edges = np.diff(np.concatenate([[0], takeover.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [[float(time[s]), float(time[e])] for s, e in zip(starts, ends, strict=True)]


def write_corrections(directory: str | Path, spans: dict[str, list[list[float]]], *, round_index: int,
                      weight: float, context: float) -> Path:
    """Write ``corrections.json`` into ``directory`` (atomically: a temporary file renamed over it).

    Args:
        directory: the directory holding the bags.
        spans: bag directory name -> takeover spans [s].
        round_index: the correction round (1 for corrections of the offline model).
        weight: the factor on the spans' sample weights.
        context: [s] history kept before each span at weight 0.
    """
    if not (np.isfinite(weight) and weight > 0):
        raise ConfigError("corrections", "weight", weight, "a positive weight")
    path = Path(directory) / CORRECTIONS_FILE
    text = json.dumps({"format": FORMAT, "round": int(round_index), "weight": float(weight),
                       "context": float(context), "bags": spans}, indent=1, sort_keys=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path


def read_corrections(directory: str | Path) -> dict:
    """The ``corrections.json`` of ``directory``.

    Raises:
        DatasetError: no such file, or not this format.
    """
    path = Path(directory) / CORRECTIONS_FILE
    if not path.is_file():
        raise DatasetError(path, "is missing", "record corrections with `lad corrections run` or "
                           "`lad serve --corrections DIR`")
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise DatasetError(path, f"is not JSON ({error.msg}, line {error.lineno})", "record it again") from None
    if value.get("format") != FORMAT or not isinstance(value.get("bags"), dict):
        raise DatasetError(path, f"has format {value.get('format')!r}", f"format {FORMAT} with a 'bags' mapping")
    return value


def _cut(signal: Signal | None, start: int, end: int) -> Signal | None:
    if signal is None:
        return None
    keep = (signal.stamps >= start) & (signal.stamps <= end)
    return Signal(signal.stamps[keep], signal.values[keep])


def correction_segments(demo: Demonstration, spans: Sequence[Sequence[float]], *, round_index: int,
                        weight: float, context: float) -> list[Demonstration]:
    """One demonstration per takeover span of ``demo``: ``context`` [s] before the span at weight 0, the span
    at ``weight``; ``lad.round`` and ``lad.correction`` (the span's number) in the metadata. Stamps are the
    lap's ([ns] from its first tick), so a span's times are the lap's times."""
    if not spans:
        return []
    origin = int(demo.driver.stamps[0])
    out = []
    for k, (t0, t1) in enumerate(spans):
        first = origin + int(round(float(t0) * 1e9))
        start, end = max(origin, first - int(round(float(context) * 1e9))), origin + int(round(float(t1) * 1e9))
        scans = tuple(ScanSource(_cut(s.signal, start, end), s.scanner) for s in demo.scans)
        if any(len(s.signal) == 0 for s in scans):
            continue  # a span after the last scan (the lap's final tick): nothing to learn from
        stamps, factors = ([start, first], [0.0, weight]) if first > start else ([first], [weight])
        factor = Signal(np.array(stamps, dtype=np.int64), np.array(factors, dtype=np.float32))
        out.append(replace(demo, source=f"{demo.source}#correction-{k}", scans=scans,
                           driver=_cut(demo.driver, start, end), assistant=_cut(demo.assistant, start, end),
                           help=_cut(demo.help, start, end), gaze=_cut(demo.gaze, start, end),
                           intended=_cut(demo.intended, start, end), weight=factor,
                           metadata={**demo.metadata, "lad.round": str(int(round_index)),
                                     "lad.correction": str(k)}))
    return out


def correction_sources(directory: str | Path) -> list:
    """Functions that read the corrections of ``directory`` (its bags and ``corrections.json``): one per bag
    with a takeover, each returning that bag's correction demonstrations (for
    :func:`lad.data.dataset.build_dataset`).

    Raises:
        DatasetError: no ``corrections.json``, or a bag it names is missing.
    """
    from lad.data.bag_reader import read_demonstration

    directory = Path(directory)
    value = read_corrections(directory)
    sources = []
    for bag, spans in sorted(value["bags"].items()):
        if not spans:
            continue
        if not (directory / bag).exists():
            raise DatasetError(directory / bag, f"is named in {CORRECTIONS_FILE} but missing",
                               "restore the bag or remove its entry")
        sources.append(lambda b=directory / bag, s=spans: correction_segments(
            read_demonstration(b), s, round_index=value["round"], weight=value["weight"], context=value["context"]))
    return sources
