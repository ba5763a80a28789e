"""The overseer: a demonstrator watching a model assist, taking over when the model's help is wrong
(interactive imitation, HG-DAgger; the thesis' platform has the takeover arbitration it needs, §4.1.3).

An :class:`Overseer` is one more :class:`~lad.agents.assistant.Assistant`: it wraps the *model* (the learned
assistant of the last round) and the *demonstrator* (the simulated or the remote assistant, each unchanged) and
asks both every tick. While the model leads, its stick is the model's angular command with the driver's linear
one (what ask-for-help gives the chair); while the demonstrator has taken over, it is the demonstrator's whole
stick. Seated with the ``takeover`` arbitration and help on, the chair therefore follows the model, or the
demonstrator during a takeover, on both axes.

The takeover rule (:class:`TakeoverRule`): while help is on, the demonstrator takes over once its own angular
command has differed from the model's by more than ``threshold`` for more than ``hold``; it hands back once they
have agreed (within the threshold) for ``release``. The model keeps running during a takeover (its window of
observations stays current, and agreement is judged on it).

Optionally (``driver_margin``) the rule also asks the driver's stick to side with the demonstrator. A demonstrator
who knows the driver's goal (the simulated assistant) can tell the model's mistakes on its own; a remote one
cannot, and where it disagrees with a model trained on its own average behaviour it is more often wrong than on
average (docs/investigations/corrections.md: its takeover targets were 4-8 times further from the driver's intent
than its demonstrations). The driver's stick is the one sign of the goal both see: the command as given,
distorted by the disability, never the intended one. With ``driver_margin`` set, the demonstrator takes over only
where that stick has been nearer its angular than the model's, on average over the last ``hold`` seconds, by the
margin, and hands back once that has lapsed for ``release``.

``takeover`` ``(B,)`` says who leads this tick, and :attr:`Overseer.log` keeps one such row per tick, in step
with the lap's trace: the takeover segments are the corrections a round records (:mod:`lad.data.corrections`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lad.agents.assistant import Assistant, assistant_command
from lad.agents.observation import AssistantObservation
from lad.core.errors import ConfigError

_FLOAT64 = np.dtype(np.float64)


@dataclass(frozen=True, kw_only=True)
class TakeoverRule:
    """When the demonstrator takes over from the model, and when it hands back.

    Args:
        threshold: [stick units, angular axis in [-1, 1]] a disagreement above this counts. 0.4 is a fifth of the
            stick's range: larger than the spread of a model that imitates well (a test-course RMS error of
            about 0.2 at the thesis' MSE of ~0.04), so a good model is left alone, and smaller than the turns a
            model that steers into a wall disagrees by (the simulated assistant turns at 0.6-1.0 in bends).
        hold: [s] how long the disagreement must last: 1.0 s is ten ticks, longer than the 0.3 s latency of a
            remote assistant and than the model's flicker at a doorway, shorter than the 2-3 s a wrong turn
            takes to bring the chair against a wall at 0.5 m/s.
        release: [s] how long the condition must have lapsed (model and demonstrator agree, or the driver sides
            with the model) before the demonstrator hands back; 1.0 s, so a takeover is a segment of at least that
            length (a correction with some context), not a flicker.
        driver_margin: [stick units, angular] if set, how much nearer the driver's angular stick must be to the
            demonstrator's angular command than to the model's, averaged over the last ``hold`` seconds
            (``|model - stick| - |demonstrator - stick|``), for the driver to side with the demonstrator; the
            demonstrator then takes over only where the driver sides with it. ``None`` (the default): the driver's
            stick is not consulted, the demonstrator judges by itself (as a person does, :meth:`for_person`).
            0.1 is the value measured (docs/investigations/corrections.md): the mean angular offset of the
            thesis' drivers' disabilities (0.098 for driver-1, 0.125 for driver-2, ``lad disability show``); with
            the demonstrator right and the model wrong by more than the 0.4 threshold the difference is then at
            least 0.4 - 2 × 0.1 = 0.2 on average, and with the model right at most -0.2, so 0.1 sits between, and
            the average over the hold evens out the disability's white noise (0.03 per tick). At full size it
            kept the remote demonstrator's wrong takeovers out, and nearly all others with them (0-3.5 s of
            corrections per round instead of 5-10 % of the driving time), and the rounds assisted no better, so
            it is not the default.
        dt: [s] the triad's tick.
    """

    threshold: float = 0.4
    hold: float = 1.0
    release: float = 1.0
    driver_margin: float | None = None
    dt: float = 0.1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.threshold) and 0 < self.threshold < 2):
            raise ConfigError("TakeoverRule", "threshold", self.threshold, "a stick difference in (0, 2)")
        for name in ("hold", "release"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError("TakeoverRule", name, value, "a non-negative time [s]")
        if self.driver_margin is not None and not (math.isfinite(self.driver_margin)
                                                   and 0 <= self.driver_margin < 2):
            raise ConfigError("TakeoverRule", "driver_margin", self.driver_margin,
                              "a stick difference in [0, 2), or None to leave the driver's stick out")
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ConfigError("TakeoverRule", "dt", self.dt, "a positive tick [s]")

    @property
    def window(self) -> int:
        """Ticks the driver's preference is averaged over: ``hold`` in ticks, at least one."""
        return max(1, round(self.hold / self.dt))

    def wants(self, model: np.ndarray, demonstrator: np.ndarray, preference: np.ndarray | None) -> np.ndarray:
        """Whether the demonstrator wants the lead this tick, ``(B,)`` bool (before help and timing).

        Args:
            model: ``(B,)`` the model's angular command.
            demonstrator: ``(B,)`` the demonstrator's angular command.
            preference: ``(B,)`` the mean over the last :attr:`window` ticks of ``|model - stick| -
                |demonstrator - stick|`` (the driver's angular stick; > 0: nearer the demonstrator); None
                (not computed) when ``driver_margin`` is None.
        """
        disagree = np.abs(demonstrator - model) > self.threshold
        if self.driver_margin is None:
            return disagree
        return disagree & (preference > self.driver_margin)

    def step(self, disagree: np.ndarray, taken: np.ndarray, timer: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One tick of the rule for a batch.

        Args:
            disagree: ``(B,)`` bool, the demonstrator wants the lead this tick (:meth:`wants`, and help is on).
            taken: ``(B,)`` bool, the demonstrator leads (before this tick).
            timer: ``(B,)`` [s] how long the condition that would switch the lead has held.

        Returns:
            ``(taken (B,), timer (B,))`` after this tick (new arrays).
        """
        switching = np.where(taken, ~disagree, disagree)  # what would change the lead
        timer = np.where(switching, timer + self.dt, 0.0)
        limit = np.where(taken, self.release, self.hold)
        flip = switching & (timer > limit - 1e-9)
        return taken ^ flip, np.where(flip, 0.0, timer)

    @classmethod
    def for_person(cls, *, release: float = 0.2, dt: float = 0.1) -> TakeoverRule:
        """The rule for a person watching a model (``lad serve --corrections``): their own judgement is the
        disagreement, so they take over at the first tick they engage (``hold`` 0) and hand back once they have
        let go for ``release`` [s]. 0.2 s (two ticks) bridges a stick swept through its centre, far shorter than
        the second a person takes to see that the model drives well again."""
        return cls(hold=0.0, release=release, driver_margin=None, dt=dt)


def burden(driven_s: float, takeover_s: float, takeovers: int) -> tuple[float, float]:
    """The assistant's burden: ``(fraction of driving time taken over, takeovers per minute)``; ``(nan, nan)``
    before any driving.

    Example:
        >>> burden(120.0, 30.0, 4)
        (0.25, 2.0)
    """
    if driven_s <= 0:
        return math.nan, math.nan
    return takeover_s / driven_s, takeovers / (driven_s / 60.0)


class Overseer:
    """A demonstrator overseeing a model: see the module docstring.

    Args:
        model: the assistant being corrected (e.g. a :class:`lad.learn.assistant.LearnedAssistant`).
        demonstrator: who corrects it (the simulated or the remote assistant).
        rule: the takeover rule.
        keep_log: keep :attr:`log`, one ``(B,)`` row per tick.

    Example:
        >>> from lad.agents.assistant import SimulatedAssistant
        >>> overseer = Overseer(model, SimulatedAssistant())  # doctest: +SKIP
        >>> seat = Seat(driver="driver-1", assistant=overseer, help_policy=HelpPolicy(kind="always"))  # doctest: +SKIP
    """

    def __init__(self, model: Assistant, demonstrator: Assistant, rule: TakeoverRule | None = None, *,
                 keep_log: bool = True):
        self.model, self.demonstrator = model, demonstrator
        self.rule = rule or TakeoverRule()
        self.name = f"{getattr(model, 'name', 'model')} overseen by {getattr(demonstrator, 'name', 'demonstrator')}"
        self.keep_log = keep_log
        self.reset(1, np.random.default_rng(0))

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        """A fresh run for ``batch_size`` wheelchairs: the model leads everywhere; both wrapped assistants reset
        (the demonstrator draws from ``rng`` first, as it would seated alone)."""
        self.demonstrator.reset(batch_size, rng)
        self.model.reset(batch_size, rng)
        self.takeover = np.zeros(batch_size, dtype=bool)
        self._timer = np.zeros(batch_size)
        self._preference = np.zeros((self.rule.window, batch_size))  # the last ticks' driver preference
        self._ticks = 0
        self.log: list[np.ndarray] = []

    def command(self, observation: AssistantObservation) -> np.ndarray:
        """The stick ``(B, 2)``: the model's angular with the driver's linear, or the demonstrator's whole stick
        where it has taken over."""
        own = assistant_command(self.demonstrator, observation)  # (B, 2)
        angular = np.asarray(self.model.act(observation), _FLOAT64).reshape(-1)  # (B,)
        help_on = (np.ones(len(angular), dtype=bool) if observation.help is None
                   else np.asarray(observation.help, dtype=bool))
        preference = (None if self.rule.driver_margin is None
                      else self._driver_preference(angular, own[:, 1], observation.driver))
        wants = help_on & self.rule.wants(angular, own[:, 1], preference)
        self.takeover, self._timer = self.rule.step(wants, self.takeover & help_on, self._timer)
        if self.keep_log:
            self.log.append(self.takeover.copy())
        model = np.stack([observation.driver[:, 0], angular], axis=1)
        return np.where(self.takeover[:, None], own, model)

    def _driver_preference(self, model: np.ndarray, demonstrator: np.ndarray, driver: np.ndarray) -> np.ndarray:
        """``(B,)`` the mean over the last :attr:`TakeoverRule.window` ticks (this one included) of ``|model -
        stick| - |demonstrator - stick|``, the driver's angular stick taken from ``driver (B, 2)``."""
        stick = np.asarray(driver, _FLOAT64)[:, 1]
        self._preference[self._ticks % len(self._preference)] = np.abs(model - stick) - np.abs(demonstrator - stick)
        self._ticks += 1
        return self._preference[:min(self._ticks, len(self._preference))].mean(axis=0)

    def act(self, observation: AssistantObservation) -> np.ndarray:
        """The angular stick ``(B,)``."""
        return self.command(observation)[:, 1]

    def takeover_log(self) -> np.ndarray:
        """``(ticks, B)`` bool: who led each tick so far (True: the demonstrator)."""
        if not self.log:
            return np.zeros((0, len(self.takeover)), dtype=bool)
        return np.stack(self.log)
