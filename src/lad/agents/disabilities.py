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

from lad.agents.disability import Composite, DisabilityComponent
from lad.agents.disability_components import PerlinDistortion, RightTurnWeakness, Tremor, WhiteNoise
from lad.core.registry import Registry

DISABILITIES: Registry[Composite] = Registry("disability")

# Each driver's character: which components, in which order, pushing which way, at scale 1.
_CHARACTERS = (
    Composite(name="driver-1", description="overshoots forward-left turns (Perlin distortion, fig. 5.3 left)",
              components=(PerlinDistortion(base=1, amplitude=0.8),
                          WhiteNoise(linear_std=0.02, angular_std=0.05))),
    Composite(name="driver-2", description="pulls to the right when driving straight (Perlin, fig. 5.3 right)",
              components=(PerlinDistortion(base=2, amplitude=0.9),
                          WhiteNoise(linear_std=0.02, angular_std=0.05))),
    Composite(name="driver-3", description="weak right turns and a jittery hand (Erb-palsy-like, thesis ch. 4)",
              components=(RightTurnWeakness(strength=0.7),
                          WhiteNoise(linear_std=0.05, angular_std=0.15))),
    Composite(name="driver-4", description="6 Hz tremor strongest at rest, mild distortion (Parkinson-like, ch. 3)",
              components=(Tremor(frequency_hz=6.0, amplitude=0.12, rest_gain=3.0, linear_fraction=0.5),
                          PerlinDistortion(base=13, amplitude=0.4))),
    Composite(name="driver-5", description="strong, busy distortion and a very noisy hand (Perlin + white noise)",
              components=(PerlinDistortion(base=6, amplitude=0.9, input_scale=1.5),
                          WhiteNoise(linear_std=0.05, angular_std=0.2))),
)
CHARACTERS: dict[str, Composite] = {c.name: c for c in _CHARACTERS}

# The amplitude scale of each character in the catalogue (`Composite.scaled`): where its mean severity ratio
# (unassisted lap time / the optimal driver's) on the training courses, 2 laps per track with seed 0, is 2.0.
# Each was found by the command beside it; `lad disability severity all --laps 2` measures the result on the
# training and validation courses (docs/disabilities.md).
CATALOGUE_SCALES: dict[str, float] = {
    "driver-1": 0.5893,  # lad disability calibrate driver-1 --ratio 2.0 --laps 2 --max-evaluations 8
    "driver-2": 0.5555,  # lad disability calibrate driver-2 --ratio 2.0 --laps 2 --tolerance 0.05 --initial-scale 0.6
    "driver-3": 0.9355,  # lad disability calibrate driver-3 --ratio 2.0 --laps 2 --tolerance 0.05 --initial-scale 0.6
    "driver-4": 0.54,  # lad disability calibrate driver-4 --ratio 2.0 --laps 2 --tolerance 0.08 --initial-scale 0.54
    "driver-5": 0.5,  # lad disability calibrate driver-5 --ratio 2.0 --laps 2 --tolerance 0.08 --initial-scale 0.5
}
for _name, _character in CHARACTERS.items():
    DISABILITIES.register(_name, _character.scaled(CATALOGUE_SCALES[_name]))
del _name, _character


def get_disability(name: str) -> Composite:
    """The built-in disability called ``name``; :class:`lad.core.errors.NotFoundError` lists the known ones."""
    return DISABILITIES.get(name)


def get_character(name: str) -> Composite:
    """A built-in disability at amplitude scale 1 (its character); the catalogue holds it scaled by
    ``catalogue_scale(name)``."""
    get_disability(name)  # the catalogue's error for an unknown name
    return CHARACTERS[name]


def catalogue_scale(name: str) -> float:
    """The amplitude scale of a built-in disability's character in the catalogue (``lad disability calibrate``)."""
    get_disability(name)
    return CATALOGUE_SCALES[name]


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
