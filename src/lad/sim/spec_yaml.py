"""Wheelchair specs as YAML files: load, save, and the built-in presets.

File format (every value is SI — metres, seconds, radians — unless its key ends in ``_deg``, which is in
degrees)::

    name: arta                        # identifier, also the preset's file name
    description: Adult powered chair  # optional
    footprint:                        # [m] (M, 2) outline in base_link, x forward, y left, origin between
      - [-0.30, -0.34]                #     the drive wheels; do not repeat the first vertex
      - [0.80, -0.34]
      - [0.80, 0.34]
      - [-0.30, 0.34]
    wheel_separation: 0.56            # [m]
    wheel_radius: 0.17                # [m]
    max_linear_speed: 1.0             # [m/s] forward
    max_reverse_speed: 0.5            # [m/s] backwards, positive
    max_angular_speed: 1.0            # [rad/s]
    max_linear_acceleration: 0.8      # [m/s²] also deceleration
    max_angular_acceleration: 1.5     # [rad/s²] also deceleration
    joystick_deadzone: 0.05           # optional, fraction of each axis (default 0.05)
    joystick_exponent: 1.0            # optional, 1 = linear (default 1.0)
    max_wheel_speed: null             # optional [m/s] limit the wheels share: |v| + |w| * wheel_separation / 2
                                      #     <= max_wheel_speed; null (default): linear and angular independent
    scanners:                         # optional list
      - name: front_left
        x: 0.76                       # [m] mount in base_link
        y: 0.30                       # [m]
        yaw_deg: 45.0                 # [deg] mount heading in base_link
        fov_deg: 240.0                # [deg] centred on the heading; a whole multiple of resolution_deg
        resolution_deg: 0.5           # optional [deg] between beams (default 0.5)
        range_min: 0.05               # optional [m] (default 0.02)
        range_max: 4.0                # [m]
        noise_std: 0.01               # optional [m] Gaussian range noise (default 0.0)
        angle_min_deg: -120.0         # optional [deg] first beam, for a scanner not centred on its heading
"""

from __future__ import annotations

import difflib
import json
import math
import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from lad.core.errors import NotFoundError, SpecError
from lad.sim.scanner import ScannerSpec
from lad.sim.spec import MAX_SCANNER_NOISE, MAX_SCANNER_RANGE, WheelchairSpec

_REQUIRED = ("name", "footprint", "wheel_separation", "wheel_radius", "max_linear_speed", "max_reverse_speed",
             "max_angular_speed", "max_linear_acceleration", "max_angular_acceleration")
_OPTIONAL = ("description", "joystick_deadzone", "joystick_exponent", "scanners", "max_wheel_speed")
_SCANNER_REQUIRED = ("name", "x", "y", "yaw_deg", "fov_deg", "range_max")
_SCANNER_DEFAULTS = {"resolution_deg": 0.5, "range_min": 0.02, "noise_std": 0.0, "angle_min_deg": None}
_UNITS = {"wheel_separation": "m", "wheel_radius": "m", "max_linear_speed": "m/s forward",
          "max_reverse_speed": "m/s backwards, positive", "max_angular_speed": "rad/s",
          "max_linear_acceleration": "m/s², also deceleration",
          "max_angular_acceleration": "rad/s², also deceleration",
          "joystick_deadzone": "fraction of each axis", "joystick_exponent": "1 = linear"}
# PyYAML (YAML 1.1) reads `1e-2` (no dot) as a string; accept that spelling as the number it obviously is.
_SCIENTIFIC = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+$")


def _preset_dir():
    return resources.files("lad.sim") / "specs"


def list_specs() -> list[str]:
    """Names of the built-in wheelchair presets, sorted (e.g. ``['arta', 'arty']``)."""
    return sorted(p.name[:-5] for p in _preset_dir().iterdir() if p.name.endswith(".yaml"))


def _looks_like_path(name: str | Path) -> bool:
    text = str(name)
    return isinstance(name, Path) or "/" in text or "\\" in text or text.endswith((".yaml", ".yml"))


def get_spec(name: str | Path) -> WheelchairSpec:
    """A built-in preset by name (``"arta"``, ``"arty"``, any case), or the spec in a YAML file given its path.

    A ``name`` that contains a path separator, ends in ``.yaml``/``.yml`` or is a :class:`pathlib.Path` is a
    file; anything else is a preset name.

    Raises:
        NotFoundError: ``name`` is neither a preset nor a path (the message lists the presets).
        SpecError: the file is missing or malformed.
    """
    if _looks_like_path(name):
        return load_spec(name)
    known = list_specs()
    name = str(name).strip().lower()  # preset names are lower case; "ARTA" means arta
    if name not in known:
        close = difflib.get_close_matches(str(name), known, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise NotFoundError(f"unknown wheelchair {name!r}; {hint}known: {', '.join(known)} "
                            "(or pass the path of a YAML spec)")
    preset = _preset_dir() / f"{name}.yaml"
    return _spec_from_text(preset.read_text(encoding="utf-8"), f"{name}.yaml (built-in preset)")


def load_spec(path: str | Path) -> WheelchairSpec:
    """Load and validate a wheelchair spec from a YAML file (format in this module's docstring).

    Raises:
        SpecError: naming the file, the field, the bad value and what would be valid.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise SpecError(path, "file", str(path), "a readable YAML wheelchair spec",
                        error.strerror or "cannot be read") from None
    return _spec_from_text(text, str(path))


def _spec_from_text(text: str, source: str) -> WheelchairSpec:
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "somewhere"
        problem = f"cannot be parsed ({error.__class__.__name__})"
        raise SpecError(source, "yaml", where, "valid YAML", problem) from None
    return spec_from_dict(data, source)


def _check_keys(data: Any, source: str, where: str, required, optional) -> None:
    allowed = tuple(required) + tuple(optional)
    if not isinstance(data, dict):
        raise SpecError(source, where or "(top level)", data, "a mapping of field: value with fields "
                        + ", ".join(allowed))
    prefix = f"{where}." if where else ""
    for key in data:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.5)
            expected = f"did you mean {close[0]!r}?" if close else "one of " + ", ".join(allowed)
            raise SpecError(source, f"{prefix}{key}", data[key], expected, "unknown field")
    for key in required:
        if key not in data:
            raise SpecError(source, f"{prefix}{key}", expected=f"a value for {key!r}")


def _as_number(source: str, name: str, value, expected: str) -> float:
    if isinstance(value, str) and _SCIENTIFIC.match(value.strip()):
        value = float(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise SpecError(source, name, value, expected)
    return float(value)


def _scanner_from_dict(data: Any, source: str, where: str) -> ScannerSpec:
    _check_keys(data, source, where, _SCANNER_REQUIRED, tuple(_SCANNER_DEFAULTS))
    values = {**_SCANNER_DEFAULTS, **data}
    name = values["name"]
    if not isinstance(name, str) or not name.strip():
        raise SpecError(source, f"{where}.name", name, "a non-empty string such as 'front_left'")

    def number(key, low, high, unit, low_open=False):
        expected = f"a number in {'(' if low_open else '['}{low:g}, {high:g}] {unit}"
        v = _as_number(source, f"{where}.{key}", values[key], expected)
        if v < low or v > high or (low_open and v == low):
            raise SpecError(source, f"{where}.{key}", v, expected)
        return v

    x = number("x", -10.0, 10.0, "m")
    y = number("y", -10.0, 10.0, "m")
    yaw = math.radians(number("yaw_deg", -360.0, 360.0, "degrees"))
    fov_deg = number("fov_deg", 0.0, 360.0, "degrees", low_open=True)
    res_deg = number("resolution_deg", 0.0, 10.0, "degrees", low_open=True)
    range_max = number("range_max", 0.0, MAX_SCANNER_RANGE, "m", low_open=True)
    range_min = number("range_min", 0.0, range_max, "m", low_open=False)
    if range_min >= range_max:
        raise SpecError(source, f"{where}.range_min", range_min, f"a range below range_max = {range_max:g} m")
    noise_std = number("noise_std", 0.0, MAX_SCANNER_NOISE, "m")
    steps = fov_deg / res_deg
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        raise SpecError(source, f"{where}.fov_deg", fov_deg,
                        f"a whole multiple of resolution_deg = {res_deg:g} (e.g. {round(steps) * res_deg:g})")
    full = abs(fov_deg - 360.0) < 1e-9
    n_beams = int(round(steps)) + (0 if full else 1)
    if values["angle_min_deg"] is None:
        angle_min = 0.0 if full else -math.radians(fov_deg) / 2
    else:
        angle_min = math.radians(number("angle_min_deg", -360.0, 360.0, "degrees"))
    try:
        return ScannerSpec(name=name, x=x, y=y, yaw=yaw, angle_min=angle_min,
                           angle_increment=math.radians(res_deg), n_beams=n_beams, range_min=range_min,
                           range_max=range_max, noise_std=noise_std)
    except SpecError as error:  # rebrand: name the file and the scanner's entry
        field = f"{where}.{error.field}"
        raise SpecError(source, field, error.value, error.expected, error.problem) from None


def spec_from_dict(data: Any, source: str = "<dict>") -> WheelchairSpec:
    """Build a spec from the parsed YAML mapping ``data``; errors name ``source`` (usually the file)."""
    _check_keys(data, source, "", _REQUIRED, _OPTIONAL)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key in _UNITS:
            kwargs[key] = _as_number(source, key, value, f"a number [{_UNITS[key]}]")
        elif key == "footprint":
            ok = isinstance(value, list) and all(
                isinstance(p, list) and len(p) == 2 and all(
                    isinstance(c, (int, float)) and not isinstance(c, bool) for c in p) for p in value)
            if not ok:
                raise SpecError(source, key, value, "a list of [x, y] vertices in metres, e.g. "
                                "[[-0.3, -0.3], [0.8, -0.3], [0.8, 0.3], [-0.3, 0.3]]")
            kwargs[key] = value
        elif key == "scanners":
            if value is None:
                value = []
            if not isinstance(value, list):
                raise SpecError(source, key, value, "a list of scanner mappings")
            kwargs[key] = tuple(_scanner_from_dict(s, source, f"scanners[{i}]") for i, s in enumerate(value))
        elif key == "description" and value is None:
            kwargs[key] = ""
        elif key == "max_wheel_speed":
            kwargs[key] = None if value is None else _as_number(
                source, key, value, "a number [m/s], or null for independent linear and angular limits")
        else:
            kwargs[key] = value
    try:
        return WheelchairSpec(**kwargs)
    except SpecError as error:  # rebrand: the file is the source people need to fix
        raise SpecError(source, error.field, error.value, error.expected, error.problem) from None


def _fmt(value: float) -> str:
    text = f"{value:.12g}"
    return text if any(c in text for c in ".en") else text + ".0"


def spec_to_yaml(spec: WheelchairSpec) -> str:
    """The spec as YAML text in the format :func:`load_spec` reads, with a unit comment on every value."""
    lines = [f"name: {json.dumps(spec.name)}", f"description: {json.dumps(spec.description)}",
             "footprint:  # [m] (M, 2) in base_link, x forward, y left, origin between the drive wheels"]
    lines += [f"  - [{_fmt(x)}, {_fmt(y)}]" for x, y in spec.footprint]
    for key, unit in _UNITS.items():
        lines.append(f"{key}: {_fmt(getattr(spec, key))}  # [{unit}]")
    wheel = "null" if spec.max_wheel_speed is None else _fmt(spec.max_wheel_speed)
    lines.append(f"max_wheel_speed: {wheel}  # [m/s] shared by |v| + |w| * wheel_separation / 2; null: independent")
    if not spec.scanners:
        lines.append("scanners: []")
    else:
        lines.append("scanners:")
    for s in spec.scanners:
        fov_deg = math.degrees(s.fov)
        centred_min = 0.0 if s.full_circle else -s.fov / 2
        lines += [
            f"  - name: {json.dumps(s.name)}",
            f"    x: {_fmt(s.x)}  # [m]",
            f"    y: {_fmt(s.y)}  # [m]",
            f"    yaw_deg: {_fmt(math.degrees(s.yaw))}  # [deg] mount heading",
            f"    fov_deg: {_fmt(fov_deg)}  # [deg]",
            f"    resolution_deg: {_fmt(math.degrees(s.angle_increment))}  # [deg]",
            f"    range_min: {_fmt(s.range_min)}  # [m]",
            f"    range_max: {_fmt(s.range_max)}  # [m]",
            f"    noise_std: {_fmt(s.noise_std)}  # [m]",
        ]
        if not np.isclose(s.angle_min, centred_min, rtol=0.0, atol=1e-12):
            lines.append(f"    angle_min_deg: {_fmt(math.degrees(s.angle_min))}  # [deg] first beam")
    return "\n".join(lines) + "\n"
