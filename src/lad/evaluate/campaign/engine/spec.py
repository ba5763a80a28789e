"""Campaign specs: a YAML file (or a built-in spec's name) naming experiments and their settings::

    name: assistive                 # the report's title
    description: drivers × assistants on the test course
    seed: 0                         # the campaign's seed: in every job's parameters, hence in its seed
    wheelchair: arta
    experiments:
      assistive:                    # the experiment's name (prefix of its tables and figures)
        kind: assistive             # an experiment kind (lad campaign kinds)
        drivers: [driver-1, driver-2]
        assistants: [none, simulated, remote]
        laps: 5

The built-in specs live beside this file in ``specs/`` (``lad campaign specs`` lists them).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from lad.core.errors import ConfigError, InputError, NotFoundError
from lad.evaluate.campaign.engine.experiment import ExperimentKind, get_experiment_kind, make_options

SPECS_DIR = Path(__file__).resolve().parents[1] / "specs"
TOP_KEYS = ("name", "description", "seed", "wheelchair", "experiments")


@dataclass(frozen=True)
class ExperimentSpec:
    """One entry of ``experiments``: its name, kind and options (the kind's options dataclass)."""

    name: str
    kind: ExperimentKind
    options: Any


@dataclass(frozen=True)
class CampaignSpec:
    """A parsed campaign spec (see the module docstring); ``text`` is the YAML it came from."""

    name: str
    description: str
    seed: int
    wheelchair: str
    experiments: tuple[ExperimentSpec, ...]
    source: str
    text: str


def builtin_specs() -> list[str]:
    """Names of the specs shipped with lad."""
    return sorted(p.stem for p in SPECS_DIR.glob("*.yaml"))


def load_spec(name_or_path: str | Path) -> CampaignSpec:
    """A spec from a YAML file, or a built-in spec by name.

    Raises:
        NotFoundError: neither a file nor a built-in name.
        ConfigError: a malformed spec (the message names the key and what is valid).
    """
    path = Path(name_or_path)
    if not path.is_file():
        builtin = SPECS_DIR / f"{name_or_path}.yaml"
        if not builtin.is_file():
            raise NotFoundError(f"campaign spec {str(name_or_path)!r}: no such file nor built-in spec "
                                f"(built in: {', '.join(builtin_specs())})")
        path = builtin
    text = path.read_text(encoding="utf-8")
    return parse_spec(text, str(path))


def parse_spec(text: str, source: str = "spec") -> CampaignSpec:
    """A spec from YAML text (see :func:`load_spec`)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise InputError(source, "", problem=f"not valid YAML ({error})") from None
    if not isinstance(data, dict):
        raise ConfigError(source, "", data, "a mapping with keys " + ", ".join(TOP_KEYS))
    for key in data:
        if key not in TOP_KEYS:
            raise ConfigError(source, key, data[key], "one of the keys " + ", ".join(TOP_KEYS))
    experiments = data.get("experiments")
    if not isinstance(experiments, dict) or not experiments:
        raise ConfigError(source, "experiments", experiments, "a mapping of experiment names to settings")
    seed = data.get("seed", 0)
    if not isinstance(seed, int) or seed < 0:
        raise ConfigError(source, "seed", seed, "a non-negative integer")
    parsed = []
    for name, entry in experiments.items():
        if not isinstance(entry, dict) or "kind" not in entry:
            raise ConfigError(source, f"experiments.{name}", entry, "a mapping with a 'kind'")
        settings = dict(entry)
        kind = get_experiment_kind(settings.pop("kind"))
        parsed.append(ExperimentSpec(str(name), kind, make_options(kind, f"{source}: experiments.{name}", settings)))
    return CampaignSpec(str(data.get("name", Path(source).stem)), str(data.get("description", "")), seed,
                        str(data.get("wheelchair", "arta")), tuple(parsed), source, text)
