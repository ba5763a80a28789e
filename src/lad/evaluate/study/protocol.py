"""The study's protocol (thesis §3.4.1): interface combinations in a balanced order, trials per combination.

Every participant sees all four combinations of interfaces — ``map`` only, ``haptic`` (map + the driver's stick
on the assistant's stick), ``gaze`` (map + the seated human's head turned by the driver's gaze) and ``both`` —
in an order counterbalanced across participants (a Williams Latin square: every combination comes in every
position, and follows every other combination, equally often over four participants). Each combination has
five trials. Three goals recur in every combination and are the only ones analysed; the other two are fillers
drawn from the remaining goals, so that the recurring three are not noticed, and so that no combination gets
more of the hard goals than another by chance. Trials within a combination come in a random order.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from lad.core.errors import InputError

#: The interface combinations and the cues each shows (besides the map and the wheelchair on it).
COMBINATIONS: dict[str, frozenset[str]] = {
    "map": frozenset(),
    "haptic": frozenset({"haptic"}),
    "gaze": frozenset({"gaze"}),
    "both": frozenset({"haptic", "gaze"}),
}


def williams_square(n: int) -> list[list[int]]:
    """A balanced Latin square of ``n`` conditions (``n`` rows for even ``n``, ``2n`` for odd ``n``): each row is an
    order; each condition appears once per position per ``n`` rows, and immediately follows each other condition
    equally often.

    Example:
        >>> williams_square(4)
        [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
    """
    if n < 1:
        raise InputError("williams_square", "n", n, "at least one condition")
    first, low, high = [0], 1, n - 1
    while len(first) < n:  # 0, 1, n-1, 2, n-2, ...
        first.append(low)
        low += 1
        if len(first) < n:
            first.append(high)
            high -= 1
    rows = [[(c + r) % n for c in first] for r in range(n)]
    if n % 2:
        rows += [row[::-1] for row in rows]
    return rows


class Trial(NamedTuple):
    """One trial of one participant."""

    index: int  # position in the participant's trials, from 0
    combination: str  # a key of COMBINATIONS
    goal: int  # the true goal
    drive: str  # the drive's name
    analysed: bool  # one of the recurring goals (only these are scored, as in the thesis)


@dataclass(frozen=True, kw_only=True)
class ProtocolConfig:
    """The shape of a participant.

    Attributes:
        trials_per_combination: trials under each combination (five in the thesis).
        analysed_goals: goals recurring in every combination and scored (three in the thesis).
    """

    trials_per_combination: int = 5
    analysed_goals: int = 3

    def __post_init__(self) -> None:
        if not 1 <= self.analysed_goals <= self.trials_per_combination:
            raise InputError("ProtocolConfig", "analysed_goals", self.analysed_goals,
                             f"between 1 and trials_per_combination ({self.trials_per_combination})")


def participant_trials(participant: int, drives_by_goal: dict[int, list[str]], *, seed: int,
                   config: ProtocolConfig | None = None, combinations: tuple[str, ...] = tuple(COMBINATIONS)
                   ) -> list[Trial]:
    """The trials of participant ``participant`` (0, 1, ...): combinations in the order of row
    ``participant mod rows`` of a Williams square over a seeded shuffle of the combinations; goals and drives
    drawn from ``seed`` and the participant's number (the same arguments give the same participant).

    Args:
        participant: the participant's number.
        drives_by_goal: goal id -> names of the drives to that goal (one is picked per trial).
        seed: the study's seed.
        config: trials per combination and analysed goals.
        combinations: the combinations to test.
    """
    config = config or ProtocolConfig()
    goals = sorted(drives_by_goal)
    fillers = config.trials_per_combination - config.analysed_goals
    if len(goals) < config.analysed_goals + (1 if fillers else 0):
        raise InputError("study", "goals", goals, f"at least {config.analysed_goals + 1} goals with drives")
    for c in combinations:
        if c not in COMBINATIONS:
            raise InputError("study", "combination", c, f"one of {list(COMBINATIONS)}")
    study_rng = np.random.default_rng([seed, 0])
    labels = list(combinations)
    study_rng.shuffle(labels)  # which combination is condition 0 of the square: fixed for the whole study
    square = williams_square(len(labels))
    order = [labels[c] for c in square[participant % len(square)]]
    rng = np.random.default_rng([seed, 1, participant])
    analysed = [int(g) for g in rng.choice(goals, size=config.analysed_goals, replace=False)]
    others = [g for g in goals if g not in analysed]
    trials: list[Trial] = []
    for combination in order:
        block = [(g, True) for g in analysed]
        block += [(int(g), False) for g in rng.choice(others, size=fillers, replace=fillers > len(others))]
        rng.shuffle(block)
        for goal, scored in block:
            names = drives_by_goal[goal]
            trials.append(Trial(len(trials), combination, goal, names[int(rng.integers(len(names)))], scored))
    return trials
