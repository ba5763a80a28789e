"""Jobs: the unit of a campaign. A job is a *kind* (a registered function), JSON parameters and named
dependencies on other jobs; its result is a JSON dict plus any files it wrote, stored on disk under a key that
hashes everything that determines it.

The key is ``sha256(code version, kind, kind version, parameters, keys of the dependencies)``: change any of
them and the job runs again; change none and it is taken from the cache. The job's *seed* hashes only the kind
and the parameters, never the scheduling order or the code version, so every executor draws the same numbers
and a code change that does not touch randomness keeps the same draws.

Adding a stage (this is how ``lad.learn``'s training and learned-model evaluation plug in)::

    from lad.evaluate.campaign import JobContext, register_job_kind

    @register_job_kind("train", version="1", units=lambda params: params["epochs"])
    def train(ctx: JobContext) -> dict:
        dataset = ctx.inputs["dataset"].path / "dataset"   # the build_dataset job's files
        model = fit(dataset, seed=ctx.seed, **ctx.params)   # deterministic in ctx.seed
        model.save(ctx.workdir / "model.onnx")               # files go into the job's directory
        return {"validation_loss": model.validation_loss}    # JSON: numbers, strings, lists, dicts

and a job of it is ``Job("train", {"epochs": 30}, {"dataset": dataset_job})``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

from lad import __version__
from lad.core.errors import ConfigError, InputError
from lad.core.registry import Registry


def canonical_json(value: Any) -> str:
    """The one JSON text of ``value`` that the hashes use (sorted keys, no spaces, tuples as lists).

    Raises:
        InputError: a value that JSON cannot hold exactly (NaN, infinity, an object).
    """
    try:
        return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as error:
        raise InputError("job", "parameters", value, "JSON values (numbers, strings, lists, dicts)",
                         str(error)) from None


# What a job's result can depend on: the package's own files, except the command line, the campaign specs (a
# spec's settings reach a job through its parameters, which are in its key anyway), the experiments (they only plan
# jobs, whose choices are the jobs' parameters, and read results into reports) and the engine's modules that
# schedule jobs and write reports, and the jobs' size estimate (it reads parameters only). The job kinds (the rest
# of ``jobs/``) are hashed, and so are this module and the store, which run them; a module that registers a job
# kind must not be listed here.
_SOURCE_SUFFIXES = (".py", ".yaml", ".yml", ".json", ".pgm", ".urdf", ".csv")
_NOT_SOURCE = ("apps", "evaluate/campaign/specs", "evaluate/campaign/__init__.py", "evaluate/campaign/experiments",
               "evaluate/campaign/jobs/sizing.py",
               *(f"evaluate/campaign/engine/{name}.py" for name in (
                   "__init__", "executors", "experiment", "report", "results", "runner", "spec")))


def source_files(package: Path | None = None) -> list[Path]:
    """The files of the ``lad`` package whose content makes up :func:`code_version`, sorted."""
    root = package or Path(__file__).resolve().parents[3]
    files = []
    for path in root.rglob("*"):
        relative = path.relative_to(root).as_posix()
        if (path.suffix in _SOURCE_SUFFIXES and path.is_file() and "__pycache__" not in relative
                and not any(relative == d or relative.startswith(d + "/") for d in _NOT_SOURCE)):
            files.append(path)
    return sorted(files, key=lambda p: p.relative_to(root).as_posix())


@functools.lru_cache(maxsize=4)
def code_version(package: Path | None = None) -> str:
    """lad's version plus a content hash of its source files (:func:`source_files`): ``0.1.0+src.3f9a…``.

    Only what is in the package counts: a commit that changes docs, tests or the command line keeps every
    cached job valid; an edit of any module a job could run (or of a course or spec file it reads) changes
    every key. The hash is the same on every machine with the same files (paths relative, sorted).
    """
    root = package or Path(__file__).resolve().parents[3]
    digest = hashlib.sha256()
    for path in source_files(root):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return f"{__version__}+src.{digest.hexdigest()[:16]}"


@dataclass(frozen=True)
class JobResult:
    """A finished job: its JSON ``value`` and ``path``, the directory holding it and any files it wrote."""

    key: str
    value: dict
    path: Path


@dataclass(frozen=True)
class JobContext:
    """What a job kind's function is given.

    Attributes:
        params: the job's parameters (JSON values).
        inputs: the results of its dependencies, by the names the job gave them.
        workdir: an empty directory for the job's files; it becomes ``JobResult.path`` once the job returns.
        seed: the job's seed (a 63-bit int from the kind and parameters; see the module docstring).
        progress: call ``progress(done, total)`` as the job's units complete — laps or epochs, ``total`` the
            job's ``units`` (:func:`register_job_kind`): the campaign's laps bar shows them while the job runs
            (through a file in the store, written at most every 0.2 s, so it is cheap to call).
    """

    params: Mapping[str, Any]
    inputs: Mapping[str, JobResult]
    workdir: Path
    seed: int
    progress: Callable[[int, int], None] = field(default=lambda done, total: None)


@dataclass(frozen=True)
class JobKind:
    """A registered stage: ``run(ctx) -> dict``; ``version`` is part of every key (bump it to redo the kind's
    jobs); ``units(params)`` is how many progress units (laps) a job counts for; ``drives``: its jobs drive
    closed-loop laps (the executor compiles the loop's kernels before the first of them,
    :mod:`lad.triad.warmup`)."""

    name: str
    run: Callable[[JobContext], dict]
    version: str = "1"
    units: Callable[[Mapping[str, Any]], int] = field(default=lambda params: 1)
    summary: str = ""
    drives: bool = False


JOB_KINDS: Registry[JobKind] = Registry("job kind")


def register_job_kind(name: str, *, version: str = "1", units: Callable[[Mapping[str, Any]], int] | None = None,
                      summary: str = "", drives: bool = False, replace: bool = False
                      ) -> Callable[[Callable[[JobContext], dict]], Callable[[JobContext], dict]]:
    """Decorator: register ``run(ctx) -> dict`` as the job kind ``name``.

    The function must be importable at module level (workers import it by name) and deterministic given
    ``ctx.params``, ``ctx.inputs`` and ``ctx.seed``. Kinds are registered on import of their module: the built-in
    ones are imported by :mod:`lad.evaluate.campaign.jobs`, which importing :mod:`lad.evaluate.campaign` imports.
    ``drives``: the kind's jobs drive closed-loop laps (see :class:`JobKind`).

    Raises:
        ConfigError: ``name`` is registered already (unless ``replace``).
    """

    def decorate(run: Callable[[JobContext], dict]) -> Callable[[JobContext], dict]:
        if name in JOB_KINDS and not replace and JOB_KINDS.get(name).run is not run:
            raise ConfigError("job kinds", "name", name, "a name not registered yet: " + ", ".join(sorted(JOB_KINDS)))
        doc = (run.__doc__ or "").strip().splitlines()
        JOB_KINDS.register(name, JobKind(name, run, version, units or (lambda params: 1),
                                         summary or (doc[0] if doc else ""), drives), replace=True)
        return run

    return decorate


def get_job_kind(name: str) -> JobKind:
    """The registered kind ``name``.

    Raises:
        NotFoundError: no such kind.
    """
    return JOB_KINDS.get(name)


def job_kinds() -> list[JobKind]:
    """Every registered kind, by name."""
    return [JOB_KINDS.get(name) for name in sorted(JOB_KINDS)]


def derive_seed(*parts: Any) -> int:
    """A 63-bit seed from JSON values (the same values give the same seed on every machine)."""
    digest = hashlib.sha256(canonical_json(list(parts)).encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


@dataclass(frozen=True, eq=False)
class Job:
    """One node of a campaign's graph.

    Args:
        kind: a registered job kind.
        params: its parameters (JSON values; tuples count as lists).
        deps: named dependencies; their results reach ``run`` as ``ctx.inputs[name]``.
        label: a short human name for progress bars and status (not part of the key).

    Example:
        >>> collect = Job("collect", {"courses": ["train-corridor"], "laps": 1})
        >>> dataset = Job("build_dataset", {}, {"demonstrations": collect})
    """

    kind: str
    params: Mapping[str, Any] = field(default_factory=dict)
    deps: Mapping[str, Job] = field(default_factory=dict)
    label: str = ""
    _keys: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", json.loads(canonical_json(dict(self.params))))
        object.__setattr__(self, "deps", dict(self.deps))
        for name, dep in self.deps.items():
            if not isinstance(dep, Job):
                raise InputError(f"job {self.kind}", f"deps[{name!r}]", dep, "a Job")

    @cached_property
    def seed(self) -> int:
        """The job's seed: from its kind and parameters only."""
        return derive_seed(self.kind, self.params)

    def key_with(self, version: str) -> str:
        """The cache key under code version ``version`` (see the module docstring)."""
        if version in self._keys:
            return self._keys[version]
        kind = get_job_kind(self.kind)
        deps = {name: dep.key_with(version) for name, dep in sorted(self.deps.items())}
        text = canonical_json({"code": version, "kind": self.kind, "kind_version": kind.version,
                               "params": self.params, "deps": deps})
        self._keys[version] = hashlib.sha256(text.encode()).hexdigest()[:20]
        return self._keys[version]

    @property
    def units(self) -> int:
        """Progress units (laps) of the job."""
        return max(0, int(get_job_kind(self.kind).units(self.params)))

    def describe(self) -> str:
        """``label`` or ``kind``."""
        return self.label or self.kind


def topological(jobs: Iterable[Job], version: str) -> list[tuple[str, Job]]:
    """Every job and dependency once, dependencies first, as ``(key, job)``; equal keys are one job."""
    order: list[tuple[str, Job]] = []
    seen: set[str] = set()

    def visit(job: Job, path: tuple[str, ...]) -> None:
        key = job.key_with(version)
        if key in path:
            raise InputError("campaign", "jobs", job.describe(), "a graph without cycles")
        if key in seen:
            return
        for dep in job.deps.values():
            visit(dep, (*path, key))
        seen.add(key)
        order.append((key, job))

    for job in jobs:
        visit(job, ())
    return order


def finite_or_none(value: float) -> float | None:
    """``value`` as a float, or ``None`` when it is NaN or infinite (JSON holds no NaN)."""
    value = float(value)
    return value if math.isfinite(value) else None
