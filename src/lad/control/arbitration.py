"""Arbitration: which command drives the wheelchair when a driver and an assistant both give one.

Three modes (thesis §4.1.3, DESIGN.md "The simulated triadic interaction"):

- ``ask_for_help``: the driver decides when to hand over steering with a button. While help is on, the
  wheelchair takes the driver's *linear* and the assistant's *angular* command; otherwise the driver's.
- ``takeover``: while help is on, the assistant's whole command; otherwise the driver's.
- ``blend``: continuous shared control, ``alpha * assistant + (1 - alpha) * driver`` on both axes, every tick,
  whatever the help button says. ``alpha`` comes from the config or per tick (per wheelchair) from the caller;
  to blend only while help is on, pass ``alpha = where(help_on, a, 0)``.

Units: arbitration is linear, so commands may be in any units as long as the driver's and the assistant's
agree — normalised joystick deflections in [-1, 1] (``lad.core.types.JoystickCommand``) or ``[m/s, rad/s]``;
the result is in the same units. The functions are pure and batched over B wheelchairs; each also returns who
steered each wheelchair (:class:`Steering`), for traces.

Example:
    >>> import numpy as np
    >>> driver = np.array([[0.8, 0.3], [0.8, 0.3]])
    >>> assistant = np.array([[0.5, -0.6], [0.5, -0.6]])
    >>> commands, steering = ask_for_help(driver, assistant, np.array([False, True]))
    >>> commands.tolist(), steering.tolist()
    ([[0.8, 0.3], [0.8, -0.6]], [0, 1])
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from lad.core.errors import ConfigError, InputError


class ArbitrationMode(str, enum.Enum):
    """How the driver's and the assistant's commands are combined."""

    ASK_FOR_HELP = "ask_for_help"
    TAKEOVER = "takeover"
    BLEND = "blend"


class Steering(enum.IntEnum):
    """Who steered a wheelchair in a tick (the ``(B,)`` int8 code every arbitration function returns)."""

    DRIVER = 0
    ASSISTANT = 1
    BLENDED = 2


@dataclass(frozen=True, kw_only=True)
class ArbitrationConfig:
    """Arbitration mode and its parameter.

    Args:
        mode: an :class:`ArbitrationMode` or its name (``"ask_for_help"``, ``"takeover"``, ``"blend"``).
        blend_alpha: [-] the assistant's weight in ``blend`` mode, in [0, 1], when the caller gives none.
    """

    mode: ArbitrationMode = ArbitrationMode.ASK_FOR_HELP
    blend_alpha: float = 0.5  # [-] assistant's share in blend mode

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "mode", ArbitrationMode(self.mode))
        except ValueError:
            raise ConfigError("ArbitrationConfig", "mode", self.mode,
                              "one of " + ", ".join(repr(m.value) for m in ArbitrationMode)) from None
        alpha = self.blend_alpha
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not 0.0 <= alpha <= 1.0:
            raise ConfigError("ArbitrationConfig", "blend_alpha", alpha, "a number in [0, 1]")
        object.__setattr__(self, "blend_alpha", float(alpha))


# -- kernels (one pass over the batch; numpy's call overhead would outweigh the work for B = 1) ---------------

_ASK, _TAKEOVER = 0, 1


@nb.njit(cache=True)
def _switch(driver, assistant, help_on, mode, out, steering) -> bool:
    for b in range(driver.shape[0]):
        d0, d1, a0, a1 = driver[b, 0], driver[b, 1], assistant[b, 0], assistant[b, 1]
        if not (math.isfinite(d0) and math.isfinite(d1) and math.isfinite(a0) and math.isfinite(a1)):
            return False
        if help_on[b]:
            out[b, 0] = a0 if mode == _TAKEOVER else d0
            out[b, 1] = a1
            steering[b] = 1
        else:
            out[b, 0] = d0
            out[b, 1] = d1
            steering[b] = 0
    return True


@nb.njit(cache=True)
def _blend(driver, assistant, alpha, out, steering) -> bool:
    for b in range(driver.shape[0]):
        a = alpha[b]
        if not (0.0 <= a <= 1.0):  # also rejects nan
            return False
        for axis in range(2):
            d, s = driver[b, axis], assistant[b, axis]
            if not (math.isfinite(d) and math.isfinite(s)):
                return False
            out[b, axis] = a * s + (1.0 - a) * d
        steering[b] = 0 if a == 0.0 else (1 if a == 1.0 else 2)
    return True


# -- public functions --------------------------------------------------------------------------------------

# dtype objects and enum members looked up once: numpy converts a type to a dtype on every call, and an enum
# member is a class attribute lookup (arbitration runs every tick).
_FLOAT64, _INT8, _BOOL = np.dtype(np.float64), np.dtype(np.int8), np.dtype(np.bool_)
_BLEND_MODE, _ASK_MODE = ArbitrationMode.BLEND, ArbitrationMode.ASK_FOR_HELP


def _commands(name: str, value, n: int | None = None) -> np.ndarray:
    array = np.ascontiguousarray(value, _FLOAT64)
    shape = array.shape
    if len(shape) == 2 and shape[1] == 2 and (n is None or shape[0] == n):  # (B, 2), every tick: checked first
        return array
    if shape == (2,):
        array = array.reshape(1, 2)
        shape = array.shape
    if len(shape) != 2 or shape[1] != 2 or (n is not None and shape[0] != n):
        shape = "(B, 2)" if n is None else f"({n}, 2), like the driver's"
        raise InputError("arbitration", name, array.shape, f"an array of shape {shape} [linear, angular]")
    return array


def _per_wheelchair(name: str, value, n: int, dtype) -> np.ndarray:
    array = np.ascontiguousarray(value, dtype)  # (a scalar comes as (1,))
    if array.shape == (n,):  # (B,), every tick: checked first
        return array
    if np.ndim(value) == 0:
        return np.full(n, array[0], dtype)
    raise InputError("arbitration", name, array.shape, f"a scalar or an array of shape ({n},)")


def _switched(driver, assistant, help_on, mode: int) -> tuple[np.ndarray, np.ndarray]:
    driver = _commands("driver", driver)
    n = driver.shape[0]
    assistant = _commands("assistant", assistant, n)
    help_on = _per_wheelchair("help_on", help_on, n, _BOOL)
    out, steering = np.empty((n, 2)), np.empty(n, _INT8)
    if not _switch(driver, assistant, help_on, mode, out, steering):
        raise InputError("arbitration", "driver/assistant", (driver.tolist(), assistant.tolist()),
                         "finite commands")
    return out, steering


def ask_for_help(driver, assistant, help_on) -> tuple[np.ndarray, np.ndarray]:
    """The driver's linear and the assistant's angular command where help is on, else the driver's command.

    Args:
        driver: ``(B, 2)`` the driver's ``[linear, angular]`` command (joystick units or m/s, rad/s).
        assistant: ``(B, 2)`` the assistant's command, in the driver's units.
        help_on: ``(B,)`` bool (or one bool for all), the driver's help button.

    Returns:
        ``(commands (B, 2), steering (B,) int8)`` with :class:`Steering` codes: ``ASSISTANT`` where help is on
        (the assistant steers), else ``DRIVER``.

    Raises:
        InputError: wrong shapes or a non-finite command.
    """
    return _switched(driver, assistant, help_on, _ASK)


def takeover(driver, assistant, help_on) -> tuple[np.ndarray, np.ndarray]:
    """The assistant's whole command where help is on, else the driver's; arguments as :func:`ask_for_help`."""
    return _switched(driver, assistant, help_on, _TAKEOVER)


def blend(driver, assistant, alpha) -> tuple[np.ndarray, np.ndarray]:
    """``alpha * assistant + (1 - alpha) * driver`` on both axes.

    Args:
        driver: ``(B, 2)`` the driver's command (joystick units or m/s, rad/s).
        assistant: ``(B, 2)`` the assistant's command, in the driver's units.
        alpha: [-] the assistant's weight in [0, 1], one for all or ``(B,)`` (e.g. changing every tick).

    Returns:
        ``(commands (B, 2), steering (B,) int8)``: ``DRIVER`` where alpha is 0, ``ASSISTANT`` where it is 1,
        ``BLENDED`` in between.

    Raises:
        InputError: wrong shapes, a non-finite command or an alpha outside [0, 1].
    """
    driver = _commands("driver", driver)
    n = driver.shape[0]
    assistant = _commands("assistant", assistant, n)
    alpha = _per_wheelchair("alpha", alpha, n, _FLOAT64)
    out, steering = np.empty((n, 2)), np.empty(n, _INT8)
    if not _blend(driver, assistant, alpha, out, steering):
        bad = alpha[~((alpha >= 0.0) & (alpha <= 1.0))]
        if bad.size:
            raise InputError("blend", "alpha", bad.tolist(), "weights in [0, 1]")
        raise InputError("blend", "driver/assistant", (driver.tolist(), assistant.tolist()), "finite commands")
    return out, steering


def arbitrate(driver, assistant, help_on, config: ArbitrationConfig | None = None, *,
              alpha=None) -> tuple[np.ndarray, np.ndarray]:
    """Combine the commands of a batch by ``config.mode``; see :func:`ask_for_help`, :func:`takeover`, :func:`blend`.

    Args:
        driver: ``(B, 2)`` the driver's command.
        assistant: ``(B, 2)`` the assistant's command, in the same units.
        help_on: ``(B,)`` bool, the help button (ignored by ``blend``).
        config: the mode (default ``ask_for_help``) and the default blending weight.
        alpha: ``blend`` only: a weight in [0, 1], scalar or ``(B,)``, overriding ``config.blend_alpha``.

    Returns:
        ``(commands (B, 2), steering (B,) int8)`` as :class:`Steering` codes.
    """
    config = config or ArbitrationConfig()
    mode = config.mode
    if mode is _BLEND_MODE:
        return blend(driver, assistant, config.blend_alpha if alpha is None else alpha)
    if alpha is not None:
        raise InputError("arbitrate", "alpha", alpha, f"None in {mode.value!r} mode (only blend uses it)")
    return _switched(driver, assistant, help_on, _ASK if mode is _ASK_MODE else _TAKEOVER)  # (ask_for_help, takeover)
