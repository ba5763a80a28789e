"""Disabilities: how a hand-control impairment turns the driver's intended joystick command into the executed one.

A disability is a chain of *components* (``lad.agents.disability_components``: Perlin distortion, white noise,
right-turn weakness, tremor) applied in order by :class:`Composite`; each output is clipped to the joystick
square [-1, 1]² before the next component sees it. Everything that differs between the wheelchairs of a batch
lives in an explicit :class:`DisabilityState`, passed in and returned; randomness comes from the Generator the
caller passes. Lifecycle, per run of B wheelchairs::

    state = disability.initial_state(B, rng)                       # e.g. each chair's tremor phase
    executed, state = disability.apply(intended, state, time=t, rng=rng)   # every tick, intended (B, 2)
    state = state.with_levels(perlin=0.5)                          # while driving: halve the Perlin distortion

**Levels** are the thesis' "relative levels of the deterministic and random distortions, adjustable even during
the simulation". They live in the *state*, not in the config: one gain per component (by the component's
``name``) and per wheelchair, 1.0 meaning the amplitude configured, 0.0 switching the component off. The config
stays frozen, so a table a component precomputed (the Perlin map) is never rebuilt when a level changes.

Example:
    >>> import numpy as np
    >>> from lad.agents.disability_components import RightTurnWeakness
    >>> d = Composite(components=(RightTurnWeakness(strength=0.5),))
    >>> rng = np.random.default_rng(0)
    >>> state = d.initial_state(1, rng)
    >>> d.apply(np.array([[1.0, -0.8]]), state, time=0.0, rng=rng)[0].tolist()
    [[1.0, -0.4]]
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numba as nb
import numpy as np

from lad.core.errors import ConfigError, InputError

# A dtype object, not the scalar type: numpy converts a type to a dtype on every call (apply runs every tick).
_FLOAT64 = np.dtype(np.float64)


@runtime_checkable
class DisabilityComponent(Protocol):
    """One impairment mechanism; :class:`Composite` chains them.

    Components are frozen configs. ``name`` keys the component's level; it is unique within a Composite.
    """

    name: str

    def initial_state(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """Per-wheelchair parameters drawn once per run, shape ``(B, k)`` (``k`` may be 0)."""

    def apply(self, commands: np.ndarray, levels: np.ndarray, params: np.ndarray, time: np.ndarray,
              rng: np.random.Generator) -> np.ndarray:
        """Map commands ``(B, 2)`` to distorted commands ``(B, 2)`` (unclipped) at ``time`` ``(B,)`` [s].

        ``levels`` ``(B,)`` scale the configured amplitudes; ``params`` is this component's ``(B, k)`` state.
        """

    def apply_mean(self, commands: np.ndarray, levels: np.ndarray) -> np.ndarray:
        """The deterministic, time-averaged part of :meth:`apply` (zero-mean noise and oscillation left out)."""

    # Optional, and the built-in components have it: ``apply_to_stick(commands, levels, params, time, rng) -> None``
    # writes ``clip(apply(commands, ...), -1, 1)`` into ``commands`` (float64 ``(B, 2)``) with the same draws from
    # ``rng``, ``time`` [s] being a float or ``(B,)``; :class:`Composite` takes it to make no new array per component
    # when the component's own class defines it (a subclass that changes ``apply`` is not bypassed).
    # Optional too: ``scaled(factor) -> component``, the same component with its amplitudes × ``factor``, which
    # :meth:`Composite.scaled` (severity calibration) needs of every component.


@runtime_checkable
class Disability(Protocol):
    """What the disabled driver needs of a disability: a pure map of commands, state in and state out."""

    name: str
    description: str

    def initial_state(self, batch_size: int, rng: np.random.Generator) -> DisabilityState:
        """The state of ``batch_size`` wheelchairs at the start of a run, all levels 1."""

    def apply(self, commands: np.ndarray, state: DisabilityState, *, time, rng: np.random.Generator,
              ) -> tuple[np.ndarray, DisabilityState]:
        """Executed commands ``(B, 2)`` in [-1, 1] for intended ``commands`` ``(B, 2)`` at ``time`` [s]."""

    def mean_command(self, commands: np.ndarray, levels: Mapping[str, float] | None = None) -> np.ndarray:
        """The deterministic part of the mapping, ``(N, 2)`` in [-1, 1], for commands ``(N, 2)``."""


@dataclass(frozen=True, kw_only=True, eq=False)
class DisabilityState:
    """Per-wheelchair state of a disability for a batch of B wheelchairs (read-only arrays).

    Attributes:
        level_names: the components' names, in chain order.
        levels: ``(B, K)`` gain of each component per wheelchair; 1 = as configured, 0 = off.
        params: one ``(B, k_i)`` array per component (e.g. the tremor's phase [rad]).
        columns: ``levels[:, k]`` of each component as a contiguous ``(B,)`` array (derived, not an argument).
    """

    level_names: tuple[str, ...]
    levels: np.ndarray  # (B, K)
    params: tuple[np.ndarray, ...]  # K × (B, k_i)
    columns: tuple[np.ndarray, ...] = field(init=False, repr=False)  # K × (B,), sliced once rather than every tick

    def __post_init__(self) -> None:
        levels = np.array(self.levels, dtype=np.float64, ndmin=2)
        if levels.shape[1] != len(self.level_names) or len(self.params) != len(self.level_names):
            raise ConfigError("DisabilityState", "levels", levels.shape,
                              f"(B, {len(self.level_names)}) levels and one params array per component")
        if not (np.all(np.isfinite(levels)) and np.all(levels >= 0.0)):
            raise ConfigError("DisabilityState", "levels", levels.tolist(), "finite gains ≥ 0")
        levels.flags.writeable = False
        params = tuple(np.array(p, dtype=np.float64) for p in self.params)
        columns = tuple(np.ascontiguousarray(levels[:, k]) for k in range(levels.shape[1]))
        for p in params + columns:
            p.flags.writeable = False
        object.__setattr__(self, "levels", levels)
        object.__setattr__(self, "params", params)
        object.__setattr__(self, "columns", columns)

    @property
    def batch_size(self) -> int:
        """B."""
        return self.levels.shape[0]

    def level(self, name: str) -> np.ndarray:
        """The gains ``(B,)`` of the component called ``name``."""
        return self.levels[:, self._index(name)]

    def with_levels(self, **gains) -> DisabilityState:
        """A new state with the named components' gains replaced (a scalar, or one per wheelchair ``(B,)``).

        Example: ``state.with_levels(perlin=0.5, white_noise=np.array([0.0, 1.0]))``.
        """
        levels = self.levels.copy()
        for name, gain in gains.items():
            value = np.asarray(gain, dtype=np.float64)
            if value.ndim > 1 or (value.ndim == 1 and len(value) != self.batch_size):
                raise ConfigError("DisabilityState", f"levels[{name!r}]", value.tolist(),
                                  f"a scalar or {self.batch_size} gains, one per wheelchair")
            levels[:, self._index(name)] = value
        return DisabilityState(level_names=self.level_names, levels=levels, params=self.params)

    def _index(self, name: str) -> int:
        try:
            return self.level_names.index(name)
        except ValueError:
            raise ConfigError("DisabilityState", "level name", name,
                              f"one of the components' names {list(self.level_names)}") from None


@nb.njit(cache=True, inline="always")
def clip_row_to_stick(commands: np.ndarray, b: int, out: np.ndarray) -> bool:
    """:func:`clip_to_stick_into` of row ``b`` alone; both its values finite?"""
    finite = True
    for axis in range(2):
        x = commands[b, axis]
        finite = finite and np.isfinite(x)
        out[b, axis] = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
    return finite


@nb.njit(cache=True)
def clip_to_stick_into(commands: np.ndarray, out: np.ndarray) -> bool:
    """Write ``clip(commands, -1, 1)`` for commands ``(B, 2)`` into ``out`` (may be ``commands``); all finite?

    The joystick square in one pass; nan stays nan, as with ``commands.clip(-1.0, 1.0)``.
    """
    finite = True
    for b in range(commands.shape[0]):
        finite = clip_row_to_stick(commands, b, out) and finite
    return finite


@nb.njit(cache=True)
def clip_to_stick(commands: np.ndarray) -> tuple[np.ndarray, bool]:
    """``(clip(commands, -1, 1), all finite)`` for commands ``(B, 2)``: the joystick square, in one pass.

    Equal to ``commands.clip(-1.0, 1.0)`` (nan stays nan); a new array.
    """
    out = np.empty_like(commands)
    return out, clip_to_stick_into(commands, out)


def _clipped_commands(commands, source: str) -> np.ndarray:
    """Commands as a new float64 ``(B, 2)`` array clipped to the joystick square; a malformed or non-finite stick
    is a typed error."""
    array = np.asarray(commands, _FLOAT64)
    if array.ndim == 1 and array.shape[0] == 2:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != 2:
        raise InputError(source, "commands", array.shape, "an array of shape (B, 2): (linear, angular) per chair")
    clipped = np.empty(array.shape)  # (the kernel writing into it saves boxing a returned array)
    if not clip_to_stick_into(array, clipped):
        raise InputError(source, "commands", array.tolist(), "finite joystick values in [-1, 1]")
    return clipped


def _stick_shaped(commands: np.ndarray) -> bool:
    """Float64 ``(B, 2)``, what the kernels take."""
    return commands.dtype == np.float64 and commands.ndim == 2 and commands.shape[1] == 2


def _clip(commands: np.ndarray) -> np.ndarray:
    """A component's output clipped to the joystick square, a new array."""
    if not _stick_shaped(commands):
        return np.asarray(commands).clip(-1.0, 1.0)
    return clip_to_stick(commands)[0]


@dataclass(frozen=True, kw_only=True)
class Composite:
    """A disability: components applied in order, clipping to [-1, 1] after each.

    A chain of built-in components a kernel can run row by row (no tremor: see
    :func:`lad.agents.disability_components.fused_chain`) is applied by one kernel call, with the same numbers.

    Args:
        components: the chain, e.g. ``(PerlinDistortion(...), WhiteNoise(...))``; names must be unique.
        name: what the catalogue calls this disability (e.g. ``"driver-1"``).
        description: one line for people.
    """

    components: tuple[DisabilityComponent, ...]
    name: str = "custom"
    description: str = ""
    level_names: tuple[str, ...] = field(init=False, repr=False)
    _in_place: tuple[bool, ...] = field(init=False, repr=False, compare=False)  # per component: apply_to_stick?
    _fused: object = field(init=False, repr=False, compare=False)  # a FusedChain of the components, or None

    def __post_init__(self) -> None:
        components = tuple(self.components)
        for c in components:
            if not isinstance(c, DisabilityComponent):
                raise ConfigError("Composite", "components", c, "disability components (e.g. WhiteNoise(...))")
        names = tuple(c.name for c in components)
        if len(set(names)) != len(names):
            raise ConfigError("Composite", "components", list(names),
                              "unique component names (give repeated kinds a name=...)")
        object.__setattr__(self, "components", components)
        object.__setattr__(self, "level_names", names)
        object.__setattr__(self, "_in_place", tuple(callable(vars(type(c)).get("apply_to_stick")) for c in components))
        # (imported here: the components' module imports this one)
        from lad.agents.disability_components import fused_chain

        object.__setattr__(self, "_fused", fused_chain(components))

    def initial_state(self, batch_size: int, rng: np.random.Generator) -> DisabilityState:
        """All levels 1; each component draws its per-wheelchair parameters from ``rng``, in chain order."""
        if int(batch_size) != batch_size or batch_size < 1:
            raise ConfigError("Composite", "batch_size", batch_size, "a positive integer")
        params = tuple(np.asarray(c.initial_state(int(batch_size), rng), dtype=np.float64).reshape(batch_size, -1)
                       for c in self.components)
        return DisabilityState(level_names=self.level_names, levels=np.ones((int(batch_size), len(params))),
                               params=params)

    def apply(self, commands, state: DisabilityState, *, time, rng: np.random.Generator,
              ) -> tuple[np.ndarray, DisabilityState]:
        """Executed commands ``(B, 2)`` in [-1, 1] for intended ``commands`` ``(B, 2)``.

        Args:
            commands: the driver's intended (linear, angular) joystick command per wheelchair, in [-1, 1].
            state: from :meth:`initial_state` (or a previous call); its levels apply.
            time: [s] the time of this tick, a scalar or one per wheelchair ``(B,)`` (the tremor's clock).
            rng: the run's Generator (white noise draws from it).

        Returns:
            ``(executed (B, 2), state)``; no component keeps memory between ticks yet, so the state comes back
            unchanged, but callers must use the returned one.
        """
        commands = _clipped_commands(commands, self.name)
        if state.level_names != self.level_names or state.batch_size != commands.shape[0]:
            raise ConfigError(self.name, "state", (state.level_names, state.batch_size),
                              f"a state of {commands.shape[0]} wheelchairs for components {list(self.level_names)}")
        batch = commands.shape[0]
        times = None  # one time per wheelchair (B,), made only when an `apply` needs it
        # (isinstance first, the common case; a tuple, as `float | int` builds a union every call)
        if isinstance(time, (float, int)) or np.ndim(time) == 0:
            time = float(time)
        else:
            time = times = np.broadcast_to(time, (batch,)).astype(float)
        if self._fused is not None:  # every component built in and row by row: one kernel, the same draws
            self._fused.apply_to_stick(commands, state.levels, rng)
            return commands, state
        own = True  # `commands` is a float64 (B, 2) array of this call's own, which components may change in place
        # (the state's lengths match the components', checked above)
        steps = zip(self.components, self._in_place, state.columns, state.params, strict=False)
        for component, in_place, levels, params in steps:
            if in_place and own:
                component.apply_to_stick(commands, levels, params, time, rng)
            else:
                times = np.full(batch, time) if times is None else times
                commands = _clip(component.apply(commands, levels, params, times, rng))  # a new array
                own = _stick_shaped(commands)
        return commands, state

    def scaled(self, factor: float) -> Composite:
        """The same disability with every component's amplitudes multiplied by ``factor`` (its ``scaled``).

        Which components, in which order, pushing which way (its character) stay; only how strongly changes.
        ``factor`` 0 is the optimal driver's stick. A component without a ``scaled`` method is a ConfigError.

        Example:
            >>> from lad.agents.disability_components import WhiteNoise
            >>> Composite(components=(WhiteNoise(angular_std=0.2),)).scaled(0.5).components[0].angular_std
            0.1
        """
        components = []
        for c in self.components:
            scale = getattr(c, "scaled", None)
            if not callable(scale):
                raise ConfigError(self.name, "components", type(c).__name__,
                                  "components with a scaled(factor) method to scale their amplitudes")
            components.append(scale(factor))
        return Composite(components=tuple(components), name=self.name, description=self.description)

    def mean_command(self, commands, levels: Mapping[str, float] | None = None) -> np.ndarray:
        """The deterministic part of the mapping (no noise, no tremor), ``(N, 2)`` clipped to [-1, 1].

        Args:
            commands: intended commands ``(N, 2)``.
            levels: optional gains by component name (the others stay 1).
        """
        commands = _clipped_commands(commands, self.name)
        levels = dict(levels or {})
        unknown = set(levels) - set(self.level_names)
        if unknown:
            raise ConfigError(self.name, "levels", sorted(unknown), f"names among {list(self.level_names)}")
        for component in self.components:
            gain = np.full(commands.shape[0], float(levels.get(component.name, 1.0)))
            commands = _clip(component.apply_mean(commands, gain))
        return commands


def joystick_axis(n: int) -> np.ndarray:
    """The ``n`` evenly spaced values of one joystick axis from -1 to 1 that :func:`distortion_map` uses."""
    if int(n) != n or n < 2:
        raise ConfigError("distortion_map", "n", n, "an integer ≥ 2")
    return np.linspace(-1.0, 1.0, int(n))


def distortion_map(disability: Disability, n: int = 101, *, levels: Mapping[str, float] | None = None,
                   ) -> np.ndarray:
    """The deterministic angular offset over the joystick square, for plotting (thesis fig. 5.3).

    Args:
        disability: any disability.
        n: samples per axis.
        levels: optional gains by component name.

    Returns:
        ``(n, n)``: entry ``[i, j]`` is executed minus intended angular command at ``angular = axis[i]``,
        ``linear = axis[j]``, with ``axis = joystick_axis(n)`` — rows are angular, columns linear, so
        ``imshow(m, origin="lower", extent=(-1, 1, -1, 1))`` puts linear on x and angular on y.
    """
    axis = joystick_axis(n)
    linear, angular = np.meshgrid(axis, axis)  # (n, n) each, rows = angular
    commands = np.stack([linear.ravel(), angular.ravel()], axis=1)  # (n², 2)
    executed = disability.mean_command(commands, levels)
    return (executed[:, 1] - commands[:, 1]).reshape(n, n)
