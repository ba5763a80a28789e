"""Who drives in a campaign: catalogue names, disability files, or a population of generated drivers.

A spec's ``drivers`` is a list of catalogue names (``driver-3``) and disability files (``people/anna.yaml``,
relative to the working directory), or a population drawn by the generator::

    drivers: {generate: {count: 20, seed: 100, severity: [1.6, 2.4]}}

Driver ``i`` of the population is ``lad disability generate --seed SEED+i`` calibrated to a severity ratio, the
``count`` targets evenly spaced over ``[low, high]`` (their midpoint when ``count`` is 1); without ``severity``
each is the drawn character at scale 1 and no laps are spent calibrating. Its other keys: ``kinds`` (default
all four), and for the calibration ``laps`` per track (2), ``courses`` (the training courses), ``tolerance``
(0.05), ``max_evaluations`` (8) and ``cap_factor`` (4): the settings of ``lad disability calibrate``.

Each generated driver is one ``generate_driver`` job (cached like every job: the calibration runs once); the jobs
that drive it depend on it. A disability file's contents travel in the jobs' parameters, so editing the file
reruns them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lad.agents.disabilities import driver_label, get_disability
from lad.agents.disability import Composite
from lad.agents.disability_generator import DEFAULT_KINDS, check_kinds, generate_character
from lad.agents.disability_yaml import (
    disability_document,
    disability_from_dict,
    is_disability_file,
    read_disability_file,
)
from lad.core.errors import ConfigError
from lad.evaluate.campaign.engine.job import Job, JobContext, register_job_kind

GENERATE_KEYS = ("count", "seed", "severity", "kinds", "laps", "courses", "tolerance", "max_evaluations",
                 "cap_factor")


@dataclass(frozen=True, kw_only=True)
class GeneratedDrivers:
    """A population of generated drivers (the ``drivers: {generate: ...}`` of a spec; see the module docstring)."""

    count: int
    seed: int = 0
    severity: tuple[float, float] | None = None
    kinds: tuple[str, ...] = DEFAULT_KINDS
    laps: int = 2
    courses: tuple[str, ...] = ()
    tolerance: float = 0.05
    max_evaluations: int = 8
    cap_factor: float = 4.0
    source: str = "drivers.generate"

    def __post_init__(self) -> None:
        src = self.source
        if isinstance(self.count, bool) or not isinstance(self.count, int) or not 1 <= self.count <= 1000:
            raise ConfigError(src, "count", self.count, "a number of drivers from 1 to 1000")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(src, "seed", self.seed, "a non-negative integer (driver i draws seed + i)")
        if self.severity is not None:
            low_high = tuple(self.severity)
            if (len(low_high) != 2 or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in low_high)
                    or not 1.0 < low_high[0] <= low_high[1] < self.cap_factor):
                raise ConfigError(src, "severity", list(self.severity), f"[low, high] severity ratios with 1 < low "
                                  f"<= high < cap_factor ({self.cap_factor:g}), e.g. [1.6, 2.4]")
            object.__setattr__(self, "severity", (float(low_high[0]), float(low_high[1])))
        object.__setattr__(self, "kinds", check_kinds(self.kinds, src))
        if isinstance(self.laps, bool) or not isinstance(self.laps, int) or self.laps < 1:
            raise ConfigError(src, "laps", self.laps, "a positive number of calibration laps per track")
        if not (isinstance(self.max_evaluations, int) and self.max_evaluations >= 1):
            raise ConfigError(src, "max_evaluations", self.max_evaluations, "a positive number of measurements")
        if not 0.0 < self.tolerance < 0.5:
            raise ConfigError(src, "tolerance", self.tolerance, "a fraction of the target ratio in (0, 0.5)")
        if self.courses:
            from lad.evaluate.severity import check_courses

            check_courses(list(self.courses))

    def seeds(self) -> list[int]:
        """Each driver's generator seed."""
        return [self.seed + i for i in range(self.count)]

    def targets(self) -> list[float | None]:
        """Each driver's target severity ratio (None without ``severity``)."""
        if self.severity is None:
            return [None] * self.count
        if self.count == 1:
            return [0.5 * (self.severity[0] + self.severity[1])]
        return [round(float(r), 6) for r in np.linspace(self.severity[0], self.severity[1], self.count)]

    def labels(self) -> list[str]:
        """The drivers' names in tables: ``generated-SEED``."""
        return [f"generated-{s}" for s in self.seeds()]


@dataclass(frozen=True)
class CampaignDrivers:
    """A spec's drivers resolved: their labels in tables, in order, and how each reaches a job."""

    labels: tuple[str, ...]
    documents: Mapping[str, dict]  # label -> a disability file's document, carried in the jobs' parameters
    generated: GeneratedDrivers | None = None

    def generate_jobs(self) -> dict[str, Job]:
        """label -> the ``generate_driver`` job of each generated driver."""
        g = self.generated
        if g is None:
            return {}
        jobs = {}
        for label, seed, target in zip(g.labels(), g.seeds(), g.targets(), strict=True):
            params = {"seed": seed, "kinds": list(g.kinds), "severity": target, "name": label}
            if target is not None:
                params |= {"laps": g.laps, "courses": list(g.courses), "tolerance": g.tolerance,
                           "max_evaluations": g.max_evaluations, "cap_factor": g.cap_factor}
            jobs[label] = Job("generate_driver", params, label=f"generate {label}"
                              + (f" at severity {target:g}" if target is not None else ""))
        return jobs

    def job_inputs(self, label: str, generated: Mapping[str, Job]) -> tuple[dict, dict]:
        """(extra parameters, dependencies) of a job that drives ``label``."""
        if label in generated:
            return {}, {"disability": generated[label]}
        if label in self.documents:
            return {"disability": self.documents[label]}, {}
        return {}, {}


def resolve_drivers(value: Any, source: str) -> CampaignDrivers:
    """A spec's ``drivers`` (a list of names and files, or ``{generate: {...}}``), checked.

    Raises:
        ConfigError: an unknown key or value (naming it and what is valid); NotFoundError for an unknown
            name; DisabilityFileError for a malformed file.
    """
    if isinstance(value, Mapping):
        if set(value) != {"generate"} or not isinstance(value["generate"], Mapping):
            raise ConfigError(source, "drivers", dict(value), "a list of drivers or {generate: {count: N, seed: S, "
                              "severity: [low, high]}}")
        settings = dict(value["generate"])
        for key in settings:
            if key not in GENERATE_KEYS:
                raise ConfigError(f"{source}: drivers.generate", key, settings[key],
                                  "one of " + ", ".join(GENERATE_KEYS))
        if "count" not in settings:
            raise ConfigError(f"{source}: drivers.generate", "count", expected="the number of drivers to generate")
        for key in ("severity", "kinds", "courses"):
            if isinstance(settings.get(key), list):
                settings[key] = tuple(settings[key])
        generated = GeneratedDrivers(**settings, source=f"{source}: drivers.generate")
        return CampaignDrivers(tuple(generated.labels()), {}, generated)
    if isinstance(value, str) or not isinstance(value, Sequence) or not value:
        raise ConfigError(source, "drivers", value, "a non-empty list of driver names or disability files, or "
                          "{generate: {...}}")
    labels, documents = [], {}
    for item in value:
        if not isinstance(item, str):
            raise ConfigError(source, "drivers", item, "a driver name (lad disability list) or a NAME.yaml file")
        label = driver_label(item)
        if is_disability_file(item):
            file = read_disability_file(item)
            documents[label] = disability_document(file.character, scale=file.scale)
        else:
            get_disability(item)  # an unknown name fails here, listing the known ones
        if label in labels:
            raise ConfigError(source, "drivers", item, f"drivers with distinct names ({label!r} twice)")
        labels.append(label)
    return CampaignDrivers(tuple(labels), documents)


def job_disability(ctx: JobContext) -> Composite | None:
    """The disability a driving job was given: a ``generate_driver`` dependency's, or a file's document in its
    parameters; None for a catalogue name (the triad looks it up)."""
    if "disability" in ctx.inputs:
        return disability_from_dict(ctx.inputs["disability"].value["disability"], source="generate_driver job")
    if "disability" in ctx.params:
        return disability_from_dict(ctx.params["disability"], source=f"driver {ctx.params.get('driver')}")
    return None


@register_job_kind("generate_driver", drives=True,
                   summary="a generated disability, calibrated to a severity ratio if asked")
def generate_driver(ctx: JobContext) -> dict:
    """``lad disability generate``'s driver: ``seed``, ``kinds``, ``name``, and with ``severity`` (a ratio) the
    calibration's ``laps``, ``courses`` (empty: the training courses), ``tolerance``, ``max_evaluations`` and
    ``cap_factor``. Returns the disability's document and, when calibrated, the ratio reached."""
    p = ctx.params
    character = generate_character(int(p["seed"]), kinds=tuple(p["kinds"]), name=p.get("name"))
    origin: dict[str, Any] = {"generator": "campaign generate_driver", "seed": int(p["seed"]), "kinds": p["kinds"]}
    scale = 1.0
    if p.get("severity") is not None:
        from lad.evaluate.severity import summarise_severity, training_courses
        from lad.evaluate.severity_calibration import calibrate

        courses = list(p.get("courses") or training_courses())
        result = calibrate(character, float(p["severity"]), courses, int(p["laps"]), 0,
                           cap_factor=float(p["cap_factor"]), tolerance=float(p["tolerance"]),
                           max_evaluations=int(p["max_evaluations"]), initial_scale=0.6, workers=1,
                           on_laps=None)
        overall = summarise_severity(result.laps)[-1]
        scale = round(result.search.scale, 6)
        origin["calibration"] = {"target_ratio": float(p["severity"]), "ratio": round(result.search.ratio, 4),
                                 "ratio_std": round(overall["ratio"]["std"], 4), "n": overall["n"],
                                 "censored": overall["censored"], "converged": result.search.converged,
                                 "courses": courses, "laps_per_track": int(p["laps"]), "lap_seed": 0}
    return {"disability": disability_document(character, scale=scale, origin=origin), "scale": scale,
            "calibration": origin.get("calibration")}
