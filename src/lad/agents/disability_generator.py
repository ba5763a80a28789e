"""Procedurally generated disabilities: a random, valid composite of the built-in components from a seed.

The thesis' disabled drivers are procedural (§5.1.1: a Perlin distortion map with a random base, plus white
noise); :func:`generate_character` draws such a driver's *character* — which components, their parameters, at
amplitude scale 1 — from a seed and a set of kinds. Its severity is then set by one amplitude scale, measured
by :mod:`lad.evaluate.severity_calibration` (``lad disability generate --severity R``), like the catalogue's.

The draw, per kind chosen (each kind of ``kinds`` is taken with probability 1/2, at least one):

========== =========================================================================================
perlin     base uniform in [0, 10000), amplitude U(0.4, 1.0), input_scale U(0.7, 1.8), no offsets
noise      linear_std U(0.01, 0.05), angular_std U(0.05, 0.2)
right-turn strength U(0.4, 0.9)
tremor     frequency U(5.5, 7.5) Hz (clear of the 10 Hz loop's 5 Hz Nyquist frequency), amplitude
           U(0.06, 0.15), rest_gain U(1.5, 3.5), linear_fraction U(0.2, 0.8)
========== =========================================================================================

The chain's order is :data:`lad.agents.disability_yaml.KINDS`' (right-turn, perlin, tremor, noise): a weak hand
first, then the distortion and the tremor, white noise last, as the catalogue orders them.

Example:
    >>> character = generate_character(7, kinds=("perlin", "noise"))
    >>> character.name, set(character.level_names) <= {"perlin", "white_noise"}
    ('generated-7', True)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lad.agents.disability import Composite
from lad.agents.disability_components import PerlinDistortion, RightTurnWeakness, Tremor, WhiteNoise
from lad.agents.disability_yaml import KINDS
from lad.core.errors import ConfigError

DEFAULT_KINDS = tuple(KINDS)


def check_kinds(kinds: Sequence[str], source: str = "generate_character") -> tuple[str, ...]:
    """``kinds`` as a tuple, each one of :data:`KINDS` and none twice; at least one."""
    kinds = tuple(kinds)
    if not kinds:
        raise ConfigError(source, "kinds", list(kinds), "at least one of " + ", ".join(KINDS))
    for kind in kinds:
        if kind not in KINDS:
            raise ConfigError(source, "kinds", kind, "kinds among " + ", ".join(KINDS))
    if len(set(kinds)) != len(kinds):
        raise ConfigError(source, "kinds", list(kinds), "each kind at most once")
    return kinds


def _draw(kind: str, rng: np.random.Generator):
    if kind == "perlin":
        return PerlinDistortion(base=int(rng.integers(0, 10_000)), amplitude=round(float(rng.uniform(0.4, 1.0)), 4),
                                input_scale=round(float(rng.uniform(0.7, 1.8)), 4))
    if kind == "noise":
        return WhiteNoise(linear_std=round(float(rng.uniform(0.01, 0.05)), 4),
                          angular_std=round(float(rng.uniform(0.05, 0.2)), 4))
    if kind == "right-turn":
        return RightTurnWeakness(strength=round(float(rng.uniform(0.4, 0.9)), 4))
    return Tremor(frequency_hz=round(float(rng.uniform(5.5, 7.5)), 3),
                  amplitude=round(float(rng.uniform(0.06, 0.15)), 4),
                  rest_gain=round(float(rng.uniform(1.5, 3.5)), 3),
                  linear_fraction=round(float(rng.uniform(0.2, 0.8)), 3))


def generate_character(seed: int, *, kinds: Sequence[str] = DEFAULT_KINDS, name: str | None = None) -> Composite:
    """A random disability at amplitude scale 1, the same for the same ``seed`` and ``kinds``.

    Args:
        seed: any non-negative integer.
        kinds: the component kinds it may be made of (``perlin``, ``noise``, ``right-turn``, ``tremor``, in any
            order: the same set gives the same driver); each is taken with probability 1/2, at least one.
        name: the disability's name (default ``generated-SEED``).

    Parameters are rounded to 4 significant decimals, so a file written from the character reads back exactly.
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ConfigError("generate_character", "seed", seed, "a non-negative integer")
    kinds = check_kinds(kinds)
    kinds = tuple(kind for kind in KINDS if kind in kinds)  # the draw does not depend on how they were listed
    rng = np.random.default_rng([int(seed), 0x6D15AB1E])
    chosen = [kind for kind in kinds if rng.random() < 0.5]
    if not chosen:
        chosen = [kinds[int(rng.integers(0, len(kinds)))]]
    components = tuple(_draw(kind, rng) for kind in chosen)
    return Composite(components=components, name=name or f"generated-{int(seed)}",
                     description=f"generated from seed {int(seed)}: " + ", ".join(chosen))
