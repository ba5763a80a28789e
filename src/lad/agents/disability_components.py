"""The components a disability is made of: Perlin distortion, white noise, right-turn weakness and tremor.

Each is a frozen config implementing :class:`lad.agents.disability.DisabilityComponent`; chain them with
:class:`lad.agents.disability.Composite`. Commands are normalised joystick units, (linear, angular) in [-1, 1],
angular positive to the left (counter-clockwise). Every amplitude is scaled by the component's *level* (a gain
kept per wheelchair in the disability's state; 1 = as configured). ``scaled(factor)`` gives the same component
with its amplitudes multiplied, which is how ``lad disability calibrate`` sets a disability's severity.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from lad.agents.disability import clip_row_to_stick, clip_to_stick_into
from lad.agents.perlin import pnoise2
from lad.core.errors import ConfigError


def _require(ok: bool, owner: str, name: str, value, expected: str) -> None:
    if not ok:
        raise ConfigError(owner, name, value, expected)


def _finite(value) -> bool:
    number = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    return number and math.isfinite(value)


def _scale_factor(factor) -> float:
    """A component's ``scaled`` factor, checked: finite and ≥ 0."""
    _require(_finite(factor) and factor >= 0, "scaled", "factor", factor, "a finite amplitude factor ≥ 0")
    return float(factor)


def _no_params(batch_size: int) -> np.ndarray:
    return np.zeros((batch_size, 0))


class _Deterministic:
    """For components that are a fixed function of the command: no per-wheelchair state, and :meth:`apply`
    is :meth:`apply_mean` (which the component defines, with ``apply_to_stick``)."""

    def initial_state(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """No per-wheelchair parameters: ``(B, 0)``."""
        return _no_params(batch_size)

    def apply(self, commands, levels, params, time, rng) -> np.ndarray:
        """The deterministic map itself (see ``apply_mean``)."""
        return self.apply_mean(commands, levels)


@nb.njit(cache=True, inline="always")
def _bilinear_one(table: np.ndarray, linear: float, angular: float) -> float:
    """One command's bilinear reading of ``table`` (see :func:`lookup_bilinear`)."""
    n = table.shape[0]
    scale = 0.5 * (n - 1)
    u = (min(max(linear, -1.0), 1.0) + 1.0) * scale
    v = (min(max(angular, -1.0), 1.0) + 1.0) * scale
    j = min(int(u), n - 2)
    i = min(int(v), n - 2)
    fu = u - j
    fv = v - i
    low = table[i, j] + fu * (table[i, j + 1] - table[i, j])
    high = table[i + 1, j] + fu * (table[i + 1, j + 1] - table[i + 1, j])
    return low + fv * (high - low)


@nb.njit(cache=True)
def lookup_bilinear(table: np.ndarray, linear: np.ndarray, angular: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of ``table`` ``(n, n)`` sampled on the joystick square at commands ``(B,)``.

    ``table[i, j]`` is the value at ``angular = -1 + 2 i / (n - 1)``, ``linear = -1 + 2 j / (n - 1)``; commands
    outside [-1, 1] read the nearest edge. Returns ``(B,)``.
    """
    out = np.empty(linear.shape[0])
    for b in range(linear.shape[0]):
        out[b] = _bilinear_one(table, linear[b], angular[b])
    return out


# The kernels below change float64 commands ``(B, 2)`` in place (the callers pass a copy, or an array of their
# own) and then clip them to the joystick square if ``clip``: returning a new array would cost more than the work.
# Each applies a row function, which :func:`_apply_chain` also chains, row by row.


@nb.njit(cache=True, inline="always")
def _table_offset_row(commands: np.ndarray, b: int, table: np.ndarray, amplitude: float, level: float) -> None:
    commands[b, 1] += level * (amplitude * _bilinear_one(table, commands[b, 0], commands[b, 1]))


@nb.njit(cache=True, inline="always")
def _noise_row(commands: np.ndarray, b: int, noise: np.ndarray, linear_std: float, angular_std: float,
               level: float) -> None:
    commands[b, 0] = commands[b, 0] + noise[b, 0] * linear_std * level
    commands[b, 1] = commands[b, 1] + noise[b, 1] * angular_std * level


@nb.njit(cache=True, inline="always")
def _weaken_row(commands: np.ndarray, b: int, strength: float, level: float) -> None:
    if commands[b, 1] < 0.0:
        commands[b, 1] = commands[b, 1] * (1.0 - min(max(strength * level, 0.0), 1.0))


@nb.njit(cache=True)
def _add_table_offset(commands: np.ndarray, table: np.ndarray, amplitude: float, levels: np.ndarray,
                      clip: bool) -> None:
    """Add ``levels * amplitude * table(command)`` to the angular axis of ``commands``, in place."""
    for b in range(commands.shape[0]):
        _table_offset_row(commands, b, table, amplitude, levels[b])
    if clip:
        clip_to_stick_into(commands, commands)


@nb.njit(cache=True)
def _add_noise(commands: np.ndarray, noise: np.ndarray, linear_std: float, angular_std: float,
               levels: np.ndarray, clip: bool) -> None:
    """``commands += noise * [linear_std, angular_std] * levels``, in place, for unit noise ``(B, 2)``."""
    for b in range(commands.shape[0]):
        _noise_row(commands, b, noise, linear_std, angular_std, levels[b])
    if clip:
        clip_to_stick_into(commands, commands)


@nb.njit(cache=True)
def _weaken_right_turns(commands: np.ndarray, strength: float, levels: np.ndarray, clip: bool) -> None:
    """Scale the negative angular commands of ``commands`` by ``1 - clip(strength * level, 0, 1)``, in place."""
    for b in range(commands.shape[0]):
        _weaken_row(commands, b, strength, levels[b])
    if clip:
        clip_to_stick_into(commands, commands)


# Stages of a FusedChain.
_RIGHT_TURN, _NOISE, _TABLE = 0, 1, 2


@nb.njit(cache=True)
def _apply_chain(commands: np.ndarray, kinds: np.ndarray, numbers: np.ndarray, levels: np.ndarray,
                 table: np.ndarray, noise: np.ndarray) -> None:
    """Every stage ``kinds (K,)`` in order, each clipped to the joystick square, in place: the components'
    ``apply_to_stick`` one after the other, row by row (rows are independent: the same numbers). Stage ``k``'s
    constants are ``numbers[k]``, its gains ``levels[:, k]``; ``table`` is the Perlin stage's, ``noise``
    ``(B, 2)`` the white noise stage's unit draws."""
    for b in range(commands.shape[0]):
        for k in range(kinds.shape[0]):
            if kinds[k] == _RIGHT_TURN:
                _weaken_row(commands, b, numbers[k, 0], levels[b, k])
            elif kinds[k] == _NOISE:
                _noise_row(commands, b, noise, numbers[k, 0], numbers[k, 1], levels[b, k])
            else:
                _table_offset_row(commands, b, table, numbers[k, 0], levels[b, k])
            clip_row_to_stick(commands, b, commands)


_NO_TABLE = np.zeros((2, 2))
_NO_TABLE.flags.writeable = False  # (read-only like a Perlin table: the kernel is compiled once for both)
_NO_NOISE = np.zeros((0, 2))


@dataclass(frozen=True, eq=False)
class FusedChain:
    """A disability's chain applied by one kernel, :func:`fused_chain` tells when (the catalogue's but driver-4)."""

    kinds: np.ndarray  # (K,) int64 stage codes, in chain order
    numbers: np.ndarray  # (K, 2) float64 each stage's constants
    table: np.ndarray  # (n, n) the Perlin stage's table (a placeholder without one)
    noisy: bool  # a white noise stage, which draws (B, 2) standard normals every call

    def apply_to_stick(self, commands: np.ndarray, levels: np.ndarray, rng: np.random.Generator) -> None:
        """The components' ``apply_to_stick`` in chain order, written into ``commands`` (float64 ``(B, 2)``),
        with ``levels`` ``(B, K)`` (float64) and the same draws from ``rng``: the white noise's, the only one."""
        noise = rng.standard_normal(commands.shape) if self.noisy else _NO_NOISE
        _apply_chain(commands, self.kinds, self.numbers, levels, self.table, noise)


def fused_chain(components) -> FusedChain | None:
    """The chain as a :class:`FusedChain`, when every component is exactly a :class:`RightTurnWeakness`, a
    :class:`WhiteNoise` or a tabled :class:`PerlinDistortion` (none of their subclasses, which may change the
    map) and there is at most one white noise and one Perlin distortion; else None."""
    kinds, numbers, table, noisy = [], [], _NO_TABLE, False
    for c in components:
        if type(c) is RightTurnWeakness:
            kinds.append(_RIGHT_TURN)
            numbers.append((float(c.strength), 0.0))
        elif type(c) is WhiteNoise and not noisy:
            kinds.append(_NOISE)
            numbers.append((float(c.linear_std), float(c.angular_std)))
            noisy = True
        elif type(c) is PerlinDistortion and c.table is not None and table is _NO_TABLE:
            kinds.append(_TABLE)
            numbers.append((float(c.amplitude), 0.0))
            table = c.table
        else:
            return None
    if not kinds:
        return None
    return FusedChain(np.array(kinds, dtype=np.int64), np.array(numbers, dtype=np.float64).reshape(-1, 2), table,
                      noisy)


@nb.njit(cache=True)
def _add_tremor(commands: np.ndarray, reach: np.ndarray, levels: np.ndarray, cos_theta: np.ndarray,
                sin_theta: np.ndarray, amplitude: float, rest_gain: float, linear_fraction: float, clip: bool) -> None:
    """:meth:`Tremor.apply`'s arithmetic in place, given ``hypot(commands)``, ``cos θ`` and ``sin θ`` ``(B,)``.

    Those three come from numpy: its ``hypot``, ``cos`` and ``sin`` may differ from the kernel's in the last bit.
    """
    for b in range(commands.shape[0]):
        deflection = 1.0 if reach[b] > 1.0 else reach[b]  # np.minimum(1.0, reach): nan stays nan
        size = amplitude * levels[b] * (rest_gain + (1.0 - rest_gain) * deflection)
        commands[b, 0] += size * linear_fraction * cos_theta[b]
        commands[b, 1] += size * sin_theta[b]
    if clip:
        clip_to_stick_into(commands, commands)


@dataclass(frozen=True, kw_only=True)
class PerlinDistortion(_Deterministic):
    """The thesis' distortion map: an angular offset that is a smooth pseudo-random function of the command.

    ``offset = amplitude · level · pnoise2(linear · input_scale + offset_linear,
    angular · input_scale + offset_angular, base=base)`` is added to the angular command (one octave,
    lacunarity 2, persistence 0.5, as in §5.1.1). Perlin noise is 0 on its integer lattice, so with zero
    offsets the map vanishes at rest and wherever both scaled inputs are integers.

    Args:
        base: the noise seed that makes this driver's map; any integer (see :mod:`lad.agents.perlin`).
        amplitude: joystick units of angular offset per unit of noise (noise values lie in about ±0.7).
        input_scale: noise lattice cells per unit of joystick deflection: larger is a busier map.
        offset_linear: shift of the linear input in noise space [cells].
        offset_angular: shift of the angular input in noise space [cells].
        table_size: samples per axis of the map precomputed over the joystick square and read by bilinear
            interpolation; 0 evaluates the noise directly every tick (exact, slower).
        name: the component's level name.
    """

    base: int = 0
    amplitude: float = 0.5
    input_scale: float = 1.0
    offset_linear: float = 0.0
    offset_angular: float = 0.0
    table_size: int = 201
    name: str = "perlin"
    table: np.ndarray | None = field(init=False, repr=False, compare=False)  # (n, n) unit noise, rows angular

    def __post_init__(self) -> None:
        owner = "PerlinDistortion"
        _require(isinstance(self.base, int | np.integer) and not isinstance(self.base, bool), owner, "base",
                 self.base, "an integer noise seed")
        _require(_finite(self.amplitude) and self.amplitude >= 0, owner, "amplitude", self.amplitude,
                 "a finite gain ≥ 0 (joystick units per unit of noise)")
        _require(_finite(self.input_scale) and self.input_scale > 0, owner, "input_scale", self.input_scale,
                 "a positive number of noise cells per unit of deflection")
        for key in ("offset_linear", "offset_angular"):
            _require(_finite(getattr(self, key)), owner, key, getattr(self, key), "a finite shift in noise cells")
        _require(isinstance(self.table_size, int) and (self.table_size == 0 or self.table_size >= 2), owner,
                 "table_size", self.table_size, "0 (direct evaluation) or an integer ≥ 2")
        table = None
        if self.table_size:
            axis = np.linspace(-1.0, 1.0, self.table_size)
            linear, angular = np.meshgrid(axis, axis)
            table = self.noise(linear, angular)
            table.flags.writeable = False
        object.__setattr__(self, "table", table)

    def scaled(self, factor: float) -> PerlinDistortion:
        """The same map (base, lattice, offsets) with ``amplitude × factor``."""
        return dataclasses.replace(self, amplitude=self.amplitude * _scale_factor(factor))

    def noise(self, linear, angular) -> np.ndarray:
        """The unit noise (before amplitude) at commands ``linear``, ``angular`` (same shapes), evaluated directly."""
        return pnoise2(np.asarray(linear, dtype=np.float64) * self.input_scale + self.offset_linear,
                       np.asarray(angular, dtype=np.float64) * self.input_scale + self.offset_angular,
                       base=int(self.base))

    def angular_offset(self, commands: np.ndarray) -> np.ndarray:
        """The angular offset ``(B,)`` at commands ``(B, 2)`` at level 1 (from the table when there is one)."""
        linear = np.ascontiguousarray(commands[:, 0])
        angular = np.ascontiguousarray(commands[:, 1])
        if self.table is None:
            unit = np.atleast_1d(self.noise(linear, angular))
        else:
            unit = lookup_bilinear(self.table, linear, angular)
        return self.amplitude * unit

    def apply_mean(self, commands, levels) -> np.ndarray:
        """Add the map's angular offset to the angular command (the map is deterministic)."""
        out = commands.copy()
        if self.table is not None and commands.dtype == np.float64 and levels.dtype == np.float64:
            _add_table_offset(out, self.table, float(self.amplitude), levels, False)
        else:
            out[:, 1] += levels * self.angular_offset(commands)
        return out

    def apply_to_stick(self, commands, levels, params, time, rng) -> None:
        """:meth:`apply` clipped to the joystick square, written into ``commands`` (float64 ``(B, 2)``)."""
        if self.table is not None:
            _add_table_offset(commands, self.table, float(self.amplitude), levels, True)
        else:
            commands[:, 1] += levels * self.angular_offset(commands)
            clip_to_stick_into(commands, commands)


@dataclass(frozen=True, kw_only=True)
class WhiteNoise:
    """Independent Gaussian noise on each axis, drawn afresh every tick (the random part of §5.1.1).

    Args:
        linear_std: standard deviation of the noise added to the linear command [joystick units].
        angular_std: standard deviation of the noise added to the angular command [joystick units].
        name: the component's level name.
    """

    linear_std: float = 0.0
    angular_std: float = 0.1
    name: str = "white_noise"

    def __post_init__(self) -> None:
        for key in ("linear_std", "angular_std"):
            value = getattr(self, key)
            _require(_finite(value) and value >= 0, "WhiteNoise", key, value, "a finite std ≥ 0 [joystick units]")

    def scaled(self, factor: float) -> WhiteNoise:
        """The same noise with both standard deviations × ``factor``."""
        factor = _scale_factor(factor)
        return dataclasses.replace(self, linear_std=self.linear_std * factor, angular_std=self.angular_std * factor)

    def initial_state(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """No per-wheelchair parameters: ``(B, 0)``."""
        return _no_params(batch_size)

    def apply(self, commands, levels, params, time, rng) -> np.ndarray:
        """Add ``N(0, std · level)`` per axis; draws ``(B, 2)`` normals from ``rng`` every call."""
        noise = rng.standard_normal(commands.shape)
        out = np.array(commands, dtype=np.float64, order="C")
        _add_noise(out, noise, float(self.linear_std), float(self.angular_std),
                   np.ascontiguousarray(levels, dtype=np.float64), False)
        return out

    def apply_to_stick(self, commands, levels, params, time, rng) -> None:
        """:meth:`apply` clipped to the joystick square, written into ``commands`` (float64 ``(B, 2)``)."""
        noise = rng.standard_normal(commands.shape)
        _add_noise(commands, noise, float(self.linear_std), float(self.angular_std), levels, True)

    def apply_mean(self, commands, levels) -> np.ndarray:
        """Zero-mean: the identity."""
        return commands.copy()


@dataclass(frozen=True, kw_only=True)
class RightTurnWeakness(_Deterministic):
    """Difficulty in turning right (thesis ch. 4, after Soh and Demiris; e.g. Erb's palsy's weak supination).

    A right turn (negative angular command) comes out scaled by ``1 − strength · level`` (clipped to [0, 1]);
    left turns, straight driving and the linear command are untouched.

    Args:
        strength: 0 no weakness, 1 no right turn at all.
        name: the component's level name.
    """

    strength: float = 0.5
    name: str = "right_turn"

    def __post_init__(self) -> None:
        _require(_finite(self.strength) and 0.0 <= self.strength <= 1.0, "RightTurnWeakness", "strength",
                 self.strength, "a fraction in [0, 1] of the right-turn command lost")

    def scaled(self, factor: float) -> RightTurnWeakness:
        """The same weakness with ``strength × factor``, at most 1 (no right turn at all), as a level clips it."""
        return dataclasses.replace(self, strength=min(1.0, self.strength * _scale_factor(factor)))

    def apply_mean(self, commands, levels) -> np.ndarray:
        """Shrink negative angular commands (deterministic)."""
        out = np.array(commands, dtype=np.float64, order="C")
        _weaken_right_turns(out, float(self.strength), np.ascontiguousarray(levels, dtype=np.float64), False)
        return out

    def apply_to_stick(self, commands, levels, params, time, rng) -> None:
        """:meth:`apply` clipped to the joystick square, written into ``commands`` (float64 ``(B, 2)``)."""
        _weaken_right_turns(commands, float(self.strength), levels, True)


@dataclass(frozen=True, kw_only=True)
class Tremor:
    """A 4–8 Hz hand tremor that is strongest at rest (thesis ch. 3: a circular force offset on the stick).

    The stick is pushed around a circle: ``(linear_fraction · cos θ, sin θ) · A`` is added to the command, with
    ``θ = 2π · frequency_hz · t + φ`` and a per-wheelchair random phase ``φ``. The intensity falls from
    ``amplitude · rest_gain`` at rest to ``amplitude`` at full deflection, linearly in the deflection
    ``d = min(1, |command|)``: ``A = amplitude · level · (rest_gain + (1 − rest_gain) · d)``.

    The tremor is sampled at the times the caller passes. At the 10 Hz control rate a tremor above 5 Hz
    appears aliased (6 Hz as 4 Hz), as it would on a real 10 Hz joystick topic; exactly 5 Hz is the Nyquist
    frequency, where each chair's samples only alternate in sign with a phase-dependent size, so the catalogue
    avoids it.

    Args:
        frequency_hz: [Hz] the tremor's frequency, in [4, 8].
        amplitude: [joystick units] of the offset at full deflection.
        rest_gain: how many times stronger the tremor is at rest (≥ 1).
        linear_fraction: size of the linear axis' oscillation relative to the angular one (1 = a circle,
            0 = angular only).
        name: the component's level name.
    """

    frequency_hz: float = 5.5
    amplitude: float = 0.1
    rest_gain: float = 3.0
    linear_fraction: float = 0.5
    name: str = "tremor"

    def __post_init__(self) -> None:
        _require(_finite(self.frequency_hz) and 4.0 <= self.frequency_hz <= 8.0, "Tremor", "frequency_hz",
                 self.frequency_hz, "a frequency in [4, 8] Hz (pathological hand tremor)")
        _require(_finite(self.amplitude) and self.amplitude >= 0, "Tremor", "amplitude", self.amplitude,
                 "a finite amplitude ≥ 0 [joystick units]")
        _require(_finite(self.rest_gain) and self.rest_gain >= 1.0, "Tremor", "rest_gain", self.rest_gain,
                 "a gain ≥ 1 (the tremor is strongest at rest)")
        _require(_finite(self.linear_fraction) and 0.0 <= self.linear_fraction <= 1.0, "Tremor",
                 "linear_fraction", self.linear_fraction, "a fraction in [0, 1]")

    def scaled(self, factor: float) -> Tremor:
        """The same tremor (frequency, rest gain, shape) with ``amplitude × factor``."""
        return dataclasses.replace(self, amplitude=self.amplitude * _scale_factor(factor))

    def initial_state(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """Each wheelchair's phase φ [rad], uniform in [0, 2π): ``(B, 1)``."""
        return rng.uniform(0.0, 2.0 * np.pi, size=(batch_size, 1))

    def intensity(self, commands: np.ndarray, levels: np.ndarray) -> np.ndarray:
        """The tremor's amplitude ``(B,)`` [joystick units] at commands ``(B, 2)``."""
        deflection = np.minimum(1.0, np.hypot(commands[:, 0], commands[:, 1]))
        return self.amplitude * levels * (self.rest_gain + (1.0 - self.rest_gain) * deflection)

    def apply(self, commands, levels, params, time, rng) -> np.ndarray:
        """Add the circular oscillation at ``time`` ``(B,)`` [s]: ``intensity * [linear_fraction cos θ, sin θ]``
        with ``θ = 2π f time + φ``."""
        out = np.array(commands, dtype=np.float64, order="C")
        self._oscillate(out, np.ascontiguousarray(levels, dtype=np.float64), params, time, clip=False)
        return out

    def apply_to_stick(self, commands, levels, params, time, rng) -> None:
        """:meth:`apply` clipped to the joystick square, written into ``commands`` (float64 ``(B, 2)``); ``time``
        [s] is a float or ``(B,)``."""
        self._oscillate(commands, levels, params, time, clip=True)

    def _oscillate(self, commands, levels, params, time, *, clip: bool) -> None:
        """The oscillation added to ``commands`` in place: numpy's ``hypot``, ``cos`` and ``sin``, the arithmetic
        between them in one kernel (instead of a dozen small numpy operations)."""
        theta = 2.0 * np.pi * self.frequency_hz * time + params[:, 0]
        reach = np.hypot(commands[:, 0], commands[:, 1])
        _add_tremor(commands, reach, levels, np.cos(theta), np.sin(theta), float(self.amplitude),
                    float(self.rest_gain), float(self.linear_fraction), clip)

    def apply_mean(self, commands, levels) -> np.ndarray:
        """Zero-mean over time: the identity."""
        return commands.copy()
