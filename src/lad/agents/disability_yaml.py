"""Disability files: a composite of the built-in components in YAML, loaded, checked and written back.

Format (``name`` and ``components`` are required)::

    name: driver-1
    description: overshoots forward-left turns      # one line for people
    scale: 0.5893          # optional (default 1): every component's amplitudes × this (lad disability calibrate)
    components:            # applied in order, the stick clipped to [-1, 1] after each
      - kind: perlin       # PerlinDistortion: base, amplitude, input_scale, offset_linear, offset_angular, table_size
        base: 1
        amplitude: 0.8
      - kind: noise        # WhiteNoise: linear_std, angular_std
        linear_std: 0.02
        angular_std: 0.05
      # - kind: right-turn  RightTurnWeakness: strength
      # - kind: tremor      Tremor: frequency_hz, amplitude, rest_gain, linear_fraction
    origin: {}             # optional: where the file came from (lad disability generate writes its seed and
                           # calibration here); kept and shown, never read by the driver

Every component also takes ``name`` (its level name, unique within the file; the kind's default otherwise).
The disability built is ``Composite(components).scaled(scale)``: the character at scale 1 and the one factor
``lad disability calibrate`` sets, as the catalogue's five drivers ship (``lad/agents/drivers/*.yaml``).

Example:
    >>> d = disability_from_dict({"name": "mine", "components": [{"kind": "noise", "angular_std": 0.1}]})
    >>> d.components[0].angular_std
    0.1
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from lad.agents.disability import Composite
from lad.agents.disability_components import PerlinDistortion, RightTurnWeakness, Tremor, WhiteNoise
from lad.core.errors import InputError

# The component kinds a file may name, in the order `lad disability generate` chains them.
KINDS: dict[str, type] = {"right-turn": RightTurnWeakness, "perlin": PerlinDistortion, "tremor": Tremor,
                          "noise": WhiteNoise}
TOP_FIELDS = ("name", "description", "scale", "components", "origin")
SUFFIXES = (".yaml", ".yml")


class DisabilityFileError(InputError):
    """A disability file is missing, not YAML, or malformed; the message names the file, field and value."""


@dataclass(frozen=True, kw_only=True)
class DisabilityFile:
    """A disability file's contents, validated.

    Attributes:
        character: the composite at scale 1 (which components, in which order, pushing which way).
        scale: the factor on every amplitude (``Composite.scaled``).
        origin: free-form provenance (a generator's seed, a calibration's result), as written.
        source: the file, quoted in errors.
    """

    character: Composite
    scale: float = 1.0
    origin: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<dict>"

    @property
    def disability(self) -> Composite:
        """The disability the file describes: the character × scale (the character itself at scale 1)."""
        return self.character if self.scale == 1.0 else self.character.scaled(self.scale)


def is_disability_file(reference: str | Path) -> bool:
    """Whether a driver reference names a file (ends in .yaml or .yml) rather than a catalogue name."""
    return Path(str(reference)).suffix.lower() in SUFFIXES


def read_disability_file(path: str | Path) -> DisabilityFile:
    """Read and validate a disability file (see the module docstring for the format).

    Raises:
        DisabilityFileError: the file is missing, unreadable, not YAML, or a field is invalid.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DisabilityFileError(path, "", problem="file not found",
                                  expected="an existing disability YAML file (lad disability generate writes one)",
                                  ) from None
    except (OSError, UnicodeDecodeError) as error:
        raise DisabilityFileError(path, "", problem=f"cannot be read ({error})", expected="a UTF-8 YAML file") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise DisabilityFileError(path, "", problem=f"not valid YAML{where}: {getattr(error, 'problem', error)}",
                                  expected="a YAML mapping") from None
    return parse_disability(data, source=str(path))


def load_disability(path: str | Path) -> Composite:
    """The disability a file describes (its character × its scale)."""
    return read_disability_file(path).disability


def disability_from_dict(data: Any, *, source: str = "<dict>") -> Composite:
    """The disability of a parsed disability document (a campaign job carries one inline)."""
    return parse_disability(data, source=source).disability


def parse_disability(data: Any, *, source: str = "<dict>") -> DisabilityFile:
    """Validate a parsed disability document; every error names ``source``, the field, its value and what is valid."""
    if not isinstance(data, Mapping):
        raise DisabilityFileError(source, "", type(data).__name__, "a mapping with fields " + ", ".join(TOP_FIELDS),
                                  "the document is not a mapping")
    for key in data:
        if key not in TOP_FIELDS:
            raise DisabilityFileError(source, str(key), data[key], "one of the fields " + ", ".join(TOP_FIELDS),
                                      "unknown field")
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise DisabilityFileError(source, "name", name, "a short name for the driver, e.g. my-driver")
    description = data.get("description", "") or ""
    if not isinstance(description, str):
        raise DisabilityFileError(source, "description", description, "one line of text")
    scale = data.get("scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, int | float) or not math.isfinite(scale) or scale < 0:
        raise DisabilityFileError(source, "scale", scale, "a finite amplitude factor ≥ 0 (1: as written)")
    origin = data.get("origin") or {}
    if not isinstance(origin, Mapping):
        raise DisabilityFileError(source, "origin", origin, "a mapping (free-form notes on where the file came from)")
    rows = data.get("components")
    if not isinstance(rows, list) or not rows:
        raise DisabilityFileError(source, "components", rows, "a non-empty list of {kind: ..., parameters}; kinds: "
                                  + ", ".join(KINDS))
    components = [_component(row, k, source) for k, row in enumerate(rows)]
    names = [c.name for c in components]
    for k, n in enumerate(names):
        if names.index(n) != k:
            raise DisabilityFileError(source, f"components[{k}].name", n,
                                      "a level name unique in the file (give repeated kinds a name: ...)")
    character = Composite(components=tuple(components), name=name.strip(), description=description.strip())
    return DisabilityFile(character=character, scale=float(scale), origin=dict(origin), source=source)


def parameter_names(kind: str) -> list[str]:
    """The parameters a component of ``kind`` takes in a file (its dataclass' init fields)."""
    return [f.name for f in dataclasses.fields(KINDS[kind]) if f.init]


def _component(row: Any, k: int, source: str):
    where = f"components[{k}]"
    if not isinstance(row, Mapping) or "kind" not in row:
        raise DisabilityFileError(source, where, row, "a mapping {kind: KIND, parameter: value, ...}; kinds: "
                                  + ", ".join(KINDS))
    kind = row["kind"]
    if not isinstance(kind, str) or kind not in KINDS:
        raise DisabilityFileError(source, f"{where}.kind", kind, "one of " + ", ".join(KINDS))
    allowed = parameter_names(kind)
    params = {}
    for key, value in row.items():
        if key == "kind":
            continue
        if key not in allowed:
            raise DisabilityFileError(source, f"{where}.{key}", value,
                                      f"a parameter of {kind}: " + ", ".join(allowed), "unknown parameter")
        params[key] = value
    if "name" in params and (not isinstance(params["name"], str) or not params["name"].strip()):
        raise DisabilityFileError(source, f"{where}.name", params["name"], "a level name: a non-empty string")
    try:
        return KINDS[kind](**params)
    except InputError as error:  # the component's own check names the parameter and what is valid
        raise DisabilityFileError(source, f"{where}.{error.field}", error.value, error.expected) from None


def disability_document(character: Composite, *, scale: float = 1.0, origin: Mapping[str, Any] | None = None,
                        ) -> dict:
    """The document :func:`parse_disability` reads back as ``character`` × ``scale`` (parameters at their default
    are left out; the kind's default level name too)."""
    kind_of = {cls: kind for kind, cls in KINDS.items()}
    rows = []
    for component in character.components:
        cls = type(component)
        if cls not in kind_of:
            raise DisabilityFileError(character.name, "components", cls.__name__,
                                      "built-in components only: " + ", ".join(c.__name__ for c in KINDS.values()))
        row: dict[str, Any] = {"kind": kind_of[cls]}
        for f in dataclasses.fields(component):
            if not f.init:
                continue
            value = getattr(component, f.name)
            if f.default is not dataclasses.MISSING and value == f.default:
                continue
            row[f.name] = float(value) if isinstance(value, float) else int(value) if isinstance(value, int) else value
        rows.append(row)
    document: dict[str, Any] = {"name": character.name, "description": character.description}
    if scale != 1.0:
        document["scale"] = float(scale)
    document["components"] = rows
    if origin:
        document["origin"] = dict(origin)
    return document


def save_disability(path: str | Path, character: Composite, *, scale: float = 1.0,
                    origin: Mapping[str, Any] | None = None) -> Path:
    """Write ``character`` × ``scale`` as a disability file that :func:`load_disability` reads back exactly."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.safe_dump(disability_document(character, scale=scale, origin=origin), sort_keys=False,
                          allow_unicode=True, default_flow_style=None)
    path.write_text(text, encoding="utf-8")
    return path
