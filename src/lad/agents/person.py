"""People in the seats, as policies with the simulated agents' interfaces (LeRobot's teleoperators, Nav2's plugins).

A person's hands for one tick arrive as :class:`~lad.agents.observation.Hands` (batch masks and values). Each
person policy sits *beside* a simulated one and answers with the person's part where a hand is on it, and with
the simulated agent's answer elsewhere, so a seat is served the same way whoever sits in it:

- :class:`PersonDriver`: the driver's stick. A person's stick replaces the simulated driver's *intended*
  command (a disability still acts on it, as the thesis imposed a simulated impairment on a real joystick);
- :class:`PersonAssistant`: an :class:`~lad.agents.assistant.Assistant` whose stick is a person's where one
  gives it. The assistant beside it is asked every tick all the same, so its memory (a remote assistant's
  belief, a learned model's window) stays current while the person leads;
- :class:`PersonHelp`: a help policy (:class:`~lad.agents.help_policy.HelpSource`) whose button is a person's
  where one holds it; a takeover presses it and switching assistance off releases it.

Example:
    >>> import numpy as np
    >>> from lad.agents.observation import Hands
    >>> hands = Hands(driver=np.array([True, False]), driver_stick=np.array([[0.5, 0.0], [0.0, 0.0]]))
    >>> PersonDriver().intend(np.array([[1.0, 0.1], [1.0, 0.2]]), hands).tolist()
    [[0.5, 0.0], [1.0, 0.2]]
"""

from __future__ import annotations

import numpy as np

from lad.agents.assistant import Assistant, NoAssistant, assistant_command, repeated_rows
from lad.agents.help_policy import HelpSource
from lad.agents.observation import NOBODY, AssistantObservation, Hands


class PersonDriver:
    """The hands on the driver's stick: a person's where one holds it, the simulated driver's elsewhere."""

    name = "person"

    def intend(self, planned: np.ndarray, hands: Hands) -> np.ndarray:
        """The intended sticks ``(B, 2)`` [-1, 1]: ``planned`` (the simulated driver's) where no person drives."""
        if hands.driver is None:
            return planned
        return np.where(hands.driver[:, None], hands.driver_stick, planned)

    def simulated(self, mask: np.ndarray, hands: Hands) -> np.ndarray:
        """``mask (B,)`` where the simulated driver holds the stick (its recoveries, the instructor's watch)."""
        return mask if hands.driver is None else mask & ~hands.driver


class PersonAssistant:
    """A person at the assistant's seat, with ``beside`` (an :class:`Assistant`) where no person gives a stick.

    Args:
        beside: asked every tick, whoever leads; :class:`~lad.agents.assistant.NoAssistant` when omitted (a
            seat with nobody but the person: where they give no stick, the driver's own passes).
    """

    name = "person"

    def __init__(self, beside: Assistant | None = None):
        self.beside = NoAssistant() if beside is None else beside

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        """Reset the assistant beside (a person remembers for themselves)."""
        self.beside.reset(batch_size, rng)

    def act(self, observation: AssistantObservation) -> np.ndarray:
        """The angular command ``(B,)``."""
        return self.command(observation)[:, 1].copy()

    def command(self, observation: AssistantObservation) -> np.ndarray:
        """The whole stick ``(B, 2)``: the person's where one gives it (``observation.hands``), else beside's."""
        stick = assistant_command(self.beside, observation)
        hands = observation.hands or NOBODY
        if hands.assistant is None:
            return stick
        return np.where(hands.assistant[:, None], hands.assistant_stick, stick)

    def repeated(self, observation: AssistantObservation) -> np.ndarray | None:
        """``(B,)`` bool rows whose stick only repeats the driver's (beside's such rows, where no person gives
        one); ``None``: none."""
        rows = repeated_rows(self.beside, observation)
        hands = observation.hands or NOBODY
        if rows is None or hands.assistant is None:
            return rows
        return rows & ~hands.assistant


class PersonHelp:
    """The help button under people's hands, with ``beside`` (a help policy) where no person holds it.

    A person's takeover presses the button (the assistant steers both axes); assistance switched off releases
    it, whatever else presses it.
    """

    def __init__(self, beside: HelpSource):
        self.beside = beside

    @property
    def uses_obstacle_distance(self) -> bool:
        """Whether :meth:`request` reads the obstacle distance (when the policy beside does)."""
        return self.beside.uses_obstacle_distance

    def request(self, path_distance: np.ndarray, obstacle_distance: np.ndarray | None, held_until: np.ndarray,
                time: float, hands: Hands = NOBODY) -> tuple[np.ndarray, np.ndarray]:
        """The buttons ``(B,)`` and the hold times ``(B,)`` [s] (see :meth:`HelpSource.request`)."""
        pressed, held_until = self.beside.request(path_distance, obstacle_distance, held_until, time, hands)
        if hands.help is not None:
            pressed = np.where(hands.help, hands.help_pressed, pressed)
        if hands.takeover is not None:
            pressed = pressed | hands.takeover
        if hands.off is not None:
            pressed = pressed & ~hands.off
        return pressed, held_until
