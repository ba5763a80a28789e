"""The built-in disabilities ``driver-1`` … ``driver-5``: five clearly different simulated drivers (thesis fig. 5.10).

========= ============================================ ==================================================
name      impairment                                   components (in order), at scale 1
========= ============================================ ==================================================
driver-1  overshoots forward-left turns                Perlin base 1 (×0.8), light white noise
driver-2  pulls to the right when driving straight     Perlin base 2 (×0.9), light white noise
driver-3  weak right turns, jittery hand (ch. 4)       right-turn weakness 0.7, white noise
driver-4  6 Hz rest tremor, mild distortion (ch. 3)    tremor 6 Hz (×3 at rest), Perlin base 13 (×0.4)
driver-5  strong, busy distortion, very noisy hand     Perlin base 6 (×0.9, 1.5 cells per unit), noise
========= ============================================ ==================================================

Each is a disability file in the package (``lad/agents/drivers/driver-N.yaml``, :mod:`lad.agents.disability_yaml`),
the same format as a user's own; wherever a driver is named, a file path names one too (:func:`get_disability`).
The table gives each driver's *character* (:data:`CHARACTERS`): which components, in which order, pushing which
way. The catalogue holds each character with all its amplitudes multiplied by one scale
(:data:`CATALOGUE_SCALES`, :meth:`lad.agents.disability.Composite.scaled`), calibrated so that every driver's
unassisted laps take about twice the optimal driver's on the training courses (``lad disability calibrate``;
the measured severities are in docs/disabilities.md). The first two mirror the two maps of the thesis'
fig. 5.3. driver-4's tremor is at 6 Hz rather than 5 Hz: 5 Hz is the Nyquist frequency of the 10 Hz control
loop (see :class:`lad.agents.disability_components.Tremor`).

Example:
    >>> list_disabilities()
    ['driver-1', 'driver-2', 'driver-3', 'driver-4', 'driver-5']
    >>> get_disability("driver-3").description
    'weak right turns and a jittery hand (Erb-palsy-like, thesis ch. 4)'
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from lad.agents.disability import Composite, DisabilityComponent
from lad.agents.disability_yaml import is_disability_file, load_disability, read_disability_file
from lad.core.registry import Registry

DRIVERS_DIR = Path(__file__).parent / "drivers"  # the catalogue's disability files, driver-1.yaml … driver-5.yaml
CATALOGUE_NAMES = ("driver-1", "driver-2", "driver-3", "driver-4", "driver-5")

DISABILITIES: Registry[Composite] = Registry("disability")

# Each driver's character (which components, in which order, pushing which way, at scale 1) and the amplitude
# scale of its catalogue version (`Composite.scaled`): where its mean severity ratio (unassisted lap time / the
# optimal driver's) on the training courses, 2 laps per track with seed 0, is 2.0. Each file names the command
# that found its scale; `lad disability severity all --laps 2` measures the result on the training and
# validation courses (docs/disabilities.md).
_FILES = {name: read_disability_file(DRIVERS_DIR / f"{name}.yaml") for name in CATALOGUE_NAMES}
CHARACTERS: dict[str, Composite] = {name: f.character for name, f in _FILES.items()}
CATALOGUE_SCALES: dict[str, float] = {name: f.scale for name, f in _FILES.items()}
for _name, _file in _FILES.items():
    DISABILITIES.register(_name, _file.disability)
del _name, _file


def get_disability(name: str | Path) -> Composite:
    """The disability a driver reference names: a built-in one by name, or a disability file (``*.yaml``).

    Raises:
        NotFoundError: an unknown name (the message lists the known ones and says a file would do).
        DisabilityFileError: the file is missing or malformed (the message names the field and value).
    """
    if is_disability_file(name):
        return load_disability(name)
    if str(name) not in DISABILITIES:
        from lad.core.errors import NotFoundError

        raise NotFoundError(f"unknown disability {str(name)!r}; known: {', '.join(DISABILITIES.names())}, "
                            "or a disability file (NAME.yaml, see lad disability check)")
    return DISABILITIES.get(str(name))


def get_character(name: str | Path) -> Composite:
    """A disability at amplitude scale 1 (its character): a built-in one, held in the catalogue scaled by
    ``catalogue_scale(name)``, or a disability file's components as written (before its ``scale``)."""
    if is_disability_file(name):
        return read_disability_file(name).character
    get_disability(name)  # the catalogue's error for an unknown name
    return CHARACTERS[str(name)]


def catalogue_scale(name: str | Path) -> float:
    """The amplitude scale of a disability's character: the catalogue's (``lad disability calibrate``), or a
    file's ``scale``."""
    if is_disability_file(name):
        return read_disability_file(name).scale
    get_disability(name)
    return CATALOGUE_SCALES[str(name)]


def driver_label(reference: str | Path) -> str:
    """A short name for a driver reference, safe in file paths and tables: a catalogue name as is, a
    disability file by its stem (``people/anna.yaml`` -> ``anna``)."""
    return Path(str(reference)).stem if is_disability_file(reference) else str(reference)


def list_disabilities() -> list[str]:
    """The built-in disabilities' names, in catalogue order."""
    return DISABILITIES.names()


def component_summary(component: DisabilityComponent, *, omit_defaults: bool = False) -> str:
    """One line naming a component's kind and its parameters, e.g. ``"WhiteNoise(linear_std=0, angular_std=0.1)"``.

    Args:
        component: the component.
        omit_defaults: leave out parameters at their default value (shorter, for tables).
    """
    if not dataclasses.is_dataclass(component):
        return type(component).__name__
    shown = []
    for f in dataclasses.fields(component):
        if not f.init or f.name in ("name", "table_size"):
            continue
        value = getattr(component, f.name)
        if omit_defaults and f.default is not dataclasses.MISSING and value == f.default:
            continue
        shown.append(f"{f.name}={value:g}" if isinstance(value, float) else f"{f.name}={value}")
    return f"{type(component).__name__}({', '.join(shown)})"
