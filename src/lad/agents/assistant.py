"""Assistants: the ``Assistant`` protocol and the simulated (perfect) assistant.

An assistant provides an angular command every tick (thesis §4.1: only the angular component is the target of
learning and of assistance; the linear command always comes from the driver). Commands are normalised joystick
units in [-1, 1], the same units as the driver's stick.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from lad.agents.observation import AssistantObservation

# A dtype object, not the scalar type: numpy converts a type to a dtype on every call (this runs every tick).
_FLOAT64 = np.dtype(np.float64)


@runtime_checkable
class Assistant(Protocol):
    """What the triad asks of an assistant; a learned model implements this too.

    Lifecycle: ``reset(batch_size, rng)`` once per run, then ``act(observation)`` once per tick with the same
    observation history the robot has, in time order.
    """

    name: str

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        """Forget everything; prepare for ``batch_size`` wheelchairs."""

    def act(self, observation: AssistantObservation) -> np.ndarray:
        """The angular command ``(B,)`` in [-1, 1] for this tick."""

    # Optional: ``command(observation) -> (B, 2)``, its whole stick (see :func:`assistant_command`), and
    # ``repeated(observation) -> (B,) bool | None``, the rows whose stick only repeats the driver's own (see
    # :func:`repeated_rows`).


def assistant_command(assistant: Assistant, observation: AssistantObservation) -> np.ndarray:
    """The assistant's whole stick ``(B, 2)``: its own ``command`` if it has one, else the driver's linear
    with the assistant's angular (what ask-for-help uses; takeover and blending use both axes)."""
    command = getattr(assistant, "command", None)
    if command is not None:
        stick = np.asarray(command(observation), _FLOAT64)
        return stick if stick.ndim == 2 and stick.shape[1] == 2 else stick.reshape(-1, 2)
    angular = np.asarray(assistant.act(observation), _FLOAT64).reshape(-1)
    return np.stack([observation.driver[:, 0], angular], axis=1)


def repeated_rows(assistant: Assistant, observation: AssistantObservation) -> np.ndarray | None:
    """``(B,)`` bool: the rows whose stick only repeats the driver's own (the driver steered them, whatever the
    arbitration says); ``None`` when there are none. An assistant without ``repeated`` repeats nobody."""
    repeated = getattr(assistant, "repeated", None)
    return None if repeated is None else repeated(observation)


class SimulatedAssistant:
    """The thesis' simulated assistant: the optimal driver's command before the disability distorts it.

    It follows the same plan as the driver, so its signal stays correct even when the driver drifts.
    """

    name = "simulated"

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        """Nothing to remember."""

    def act(self, observation: AssistantObservation) -> np.ndarray:
        """The intended angular command ``(B,)``."""
        if observation.intended is None:
            raise ValueError("the simulated assistant needs the driver's intended command (observation.intended)")
        return np.asarray(observation.intended[:, 1], _FLOAT64).copy()

    def command(self, observation: AssistantObservation) -> np.ndarray:
        """The whole intended stick ``(B, 2)`` (for takeover and blending)."""
        if observation.intended is None:
            raise ValueError("the simulated assistant needs the driver's intended command (observation.intended)")
        return np.array(observation.intended, _FLOAT64)  # a copy


class NoAssistant:
    """No assistant: repeats the driver's own angular command, so asking for help changes nothing."""

    name = "none"

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        """Nothing to remember."""

    def act(self, observation: AssistantObservation) -> np.ndarray:
        """The driver's angular command ``(B,)``."""
        return np.asarray(observation.driver[:, 1], dtype=np.float64).copy()

    def repeated(self, observation: AssistantObservation) -> np.ndarray:
        """Every row: its stick is the driver's own."""
        return np.ones(len(observation.driver), dtype=bool)
