"""Experiment kinds: what a campaign spec's ``experiments`` entries may be. An experiment expands into jobs
(:meth:`ExperimentKind.plan`) and, once they are done, reads their results into a report
:class:`~lad.evaluate.campaign.engine.report.Section` (:meth:`ExperimentKind.report`).

The built-in kinds are the thesis' experiments in :mod:`lad.evaluate.campaign.experiments`, which register
themselves when :mod:`lad.evaluate.campaign` is imported (always so before this module: it is the parent
package). A new kind registers itself the same way with :func:`register_experiment_kind`; the engine never
imports the experiments.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lad.core.errors import ConfigError
from lad.core.registry import Registry
from lad.evaluate.campaign.engine.job import Job, JobResult
from lad.evaluate.campaign.engine.report import Section


@dataclass(frozen=True)
class ExperimentContext:
    """What an experiment kind is given.

    Attributes:
        name: the experiment's name in the spec (prefix of its tables' and figures' files).
        seed: the campaign's seed (put it in the jobs' parameters so that it reaches their seeds).
        wheelchair: the campaign's wheelchair preset or spec file.
        figures: the directory for the report's PNGs.
        result: the finished result of one of the experiment's jobs.
    """

    name: str
    seed: int
    wheelchair: str
    figures: Path
    result: Callable[[Job], JobResult]


@dataclass(frozen=True)
class ExperimentKind:
    """``options``: a frozen keyword-only dataclass of the kind's settings (the spec entry's keys);
    ``plan(options, ctx) -> list[Job]``; ``report(options, ctx, jobs) -> Section``."""

    name: str
    options: type
    plan: Callable[[Any, ExperimentContext], list[Job]]
    report: Callable[[Any, ExperimentContext, list[Job]], Section]
    summary: str = ""


EXPERIMENT_KINDS: Registry[ExperimentKind] = Registry("experiment kind")


def register_experiment_kind(kind: ExperimentKind) -> ExperimentKind:
    """Make ``kind`` usable as ``kind: <name>`` in campaign specs.

    Raises:
        ConfigError: the name is taken by another kind.
    """
    if kind.name in EXPERIMENT_KINDS and EXPERIMENT_KINDS.get(kind.name) is not kind:
        raise ConfigError("experiment kinds", "name", kind.name, "a name not registered yet")
    EXPERIMENT_KINDS.register(kind.name, kind, replace=True)
    return kind


def get_experiment_kind(name: str) -> ExperimentKind:
    """The registered experiment kind ``name``.

    Raises:
        NotFoundError: no such kind.
    """
    return EXPERIMENT_KINDS.get(name)


def experiment_kinds() -> list[ExperimentKind]:
    """Every registered experiment kind, by name."""
    return [EXPERIMENT_KINDS.get(n) for n in sorted(EXPERIMENT_KINDS)]


def make_options(kind: ExperimentKind, source: str, entry: Mapping[str, Any]) -> Any:
    """The kind's options dataclass from a spec entry (lists become tuples).

    Raises:
        ConfigError: a key the kind does not know (the message lists the ones it does).
    """
    known = {f.name: f for f in dataclasses.fields(kind.options)}
    for key in entry:
        if key not in known:
            raise ConfigError(source, key, entry[key], f"one of the {kind.name} options: {', '.join(sorted(known))}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in entry.items()}
    try:
        return kind.options(**values)
    except TypeError as error:
        raise ConfigError(source, "options", dict(entry), f"{kind.name} options", str(error)) from None
