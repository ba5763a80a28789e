"""Who sits in the seats of a batch, and the grouping that serves seats sharing an agent in one batched call.

A :class:`Seat` names a wheelchair's driver (a disability, or the optimal driver), its assistant and what
presses its help button. :func:`group_seats` turns the batch's seats into :class:`SeatGroups`: the rows of
each disability, one :class:`SeatedAssistants` (itself an :class:`~lad.agents.assistant.Assistant`) and one
:class:`SeatedHelp` (a :class:`~lad.agents.help_policy.HelpSource`) for the whole batch, each with people's
hands over it (:mod:`lad.agents.person`), so the tick asks one driver's hands, one assistant and one help
source, whoever sits where.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from lad.agents.assistant import Assistant, NoAssistant, SimulatedAssistant, assistant_command, repeated_rows
from lad.agents.disabilities import get_disability
from lad.agents.disability import Disability
from lad.agents.help_policy import HelpPolicy, HelpSource
from lad.agents.observation import NOBODY, AssistantObservation, Hands
from lad.agents.person import PersonAssistant, PersonHelp
from lad.core.errors import InputError

OPTIMAL = "optimal"


@dataclass(frozen=True, kw_only=True)
class Seat:
    """Who sits in one wheelchair of the batch: the driver, the assistant and when help is asked for.

    Args:
        driver: ``"optimal"`` or a disability's name (``lad disability list``).
        assistant: ``"none"``, ``"simulated"``, ``"remote"``, ``"person"`` (a person's stick, given each tick),
            or an :class:`~lad.agents.assistant.Assistant`.
        help_policy: what presses the help button: a :class:`~lad.agents.help_policy.HelpPolicy` (when a
            simulated driver asks), or any :class:`~lad.agents.help_policy.HelpSource`.
    """

    driver: str = OPTIMAL
    assistant: str | Assistant = "none"
    help_policy: HelpSource = field(default_factory=lambda: HelpPolicy(kind="never"))

    @property
    def assistant_name(self) -> str:
        """The assistant's name for traces and tables."""
        return self.assistant if isinstance(self.assistant, str) else getattr(self.assistant, "name", "model")


def make_assistant(seat: Seat, make_remote: Callable[[], Assistant] | None) -> Assistant:
    """The assistant a seat names: ``none``, ``simulated``, ``remote`` (through ``make_remote``), ``person``, or
    its object."""
    if not isinstance(seat.assistant, str):
        return seat.assistant
    if seat.assistant == "none":
        return NoAssistant()
    if seat.assistant == "simulated":
        return SimulatedAssistant()
    if seat.assistant == "person":
        return PersonAssistant()
    if seat.assistant == "remote":
        if make_remote is None:
            raise InputError("Seat", "assistant", "remote", "'none' or 'simulated' (no remote assistant factory)")
        return make_remote()
    raise InputError("Seat", "assistant", seat.assistant, "'none', 'simulated', 'remote', 'person' or an Assistant")


def assistant_key(seat: Seat) -> object:
    """Seats with the same key share one assistant object (one batched call)."""
    return seat.assistant if isinstance(seat.assistant, str) else id(seat.assistant)


def assistant_groups(seats: Sequence[Seat], known: Mapping[object, Assistant],
                     make: Callable[[Seat], Assistant]) -> tuple[list[tuple[Assistant, np.ndarray]], list[object]]:
    """Who assists which seats: ``([(assistant, members (B,) bool)], keys)``, one group per
    :func:`assistant_key`, in the order the seats first name it.

    A key in ``known`` keeps its assistant (and its memory); a new one gets ``make(first seat naming it)``. A
    known assistant no seat names any more is kept, with no members, in case a seat names it again.
    """
    n = len(seats)
    members: dict[object, list[int]] = {}
    for b, seat in enumerate(seats):
        members.setdefault(assistant_key(seat), []).append(b)
    groups, keys = [], []
    for key, rows in members.items():
        helper = known.get(key)
        if helper is None:
            helper = make(seats[rows[0]])
        mask = np.zeros(n, dtype=bool)
        mask[rows] = True
        groups.append((helper, mask))
        keys.append(key)
    for key, helper in known.items():
        if key not in members:
            groups.append((helper, np.zeros(n, dtype=bool)))
            keys.append(key)
    return groups, keys


def policy_groups(seats: Sequence[Seat]) -> list[tuple[HelpSource, np.ndarray]]:
    """The seats' help sources, each with the indices ``(k,)`` of the seats that follow it."""
    policies: dict[HelpSource, list[int]] = {}
    for b, seat in enumerate(seats):
        policies.setdefault(seat.help_policy, []).append(b)
    return [(policy, np.array(members)) for policy, members in policies.items()]


class SeatedAssistants:
    """The assistants of a batch's seats as one :class:`~lad.agents.assistant.Assistant`: each asked once per
    tick for the whole batch, its rows kept (a group that is the whole batch needs no row selection).

    Args:
        groups: ``[(assistant, members (B,) bool)]`` (:func:`assistant_groups`).
        keys: each group's :func:`assistant_key`.
    """

    name = "seated"

    def __init__(self, groups: Sequence[tuple[Assistant, np.ndarray]], keys: Sequence[object]):
        self.groups, self.keys = list(groups), list(keys)

    @property
    def known(self) -> dict[object, Assistant]:
        """The assistants by key (to regroup the seats and keep their memories)."""
        return dict(zip(self.keys, (helper for helper, _ in self.groups), strict=True))

    def reset(self, batch_size: int, rng: np.random.Generator) -> None:
        """Reset every assistant, in the groups' order, from one stream."""
        for helper, _ in self.groups:
            helper.reset(batch_size, rng)

    def act(self, observation: AssistantObservation) -> np.ndarray:
        """The angular commands ``(B,)``."""
        return self.command(observation)[:, 1].copy()

    def command(self, observation: AssistantObservation) -> np.ndarray:
        """The sticks ``(B, 2)``, each row from its seat's assistant."""
        if len(self.groups) == 1:
            return assistant_command(self.groups[0][0], observation)
        stick = np.empty((len(observation.driver), 2))
        for helper, members in self.groups:
            if members.any():
                stick[members] = assistant_command(helper, observation)[members]
        return stick

    def repeated(self, observation: AssistantObservation) -> np.ndarray | None:
        """``(B,)`` bool: the rows whose assistant only repeats the driver's stick; ``None``: none."""
        rows = None
        for helper, members in self.groups:
            own = repeated_rows(helper, observation)
            if own is not None:
                rows = own & members if rows is None else rows | (own & members)
        return rows


def _rows(hands: Hands, members: np.ndarray) -> Hands:
    """``hands`` for the rows ``members`` only."""
    return Hands(*(None if part is None else part[members] for part in hands))


class SeatedHelp:
    """The help sources of a batch's seats as one :class:`~lad.agents.help_policy.HelpSource`.

    Args:
        policies: ``[(help source, member indices (k,))]`` (:func:`policy_groups`).
    """

    def __init__(self, policies: Sequence[tuple[HelpSource, np.ndarray]]):
        self.policies = list(policies)
        self.uses_obstacle_distance = any(policy.uses_obstacle_distance for policy, _ in self.policies)

    def request(self, path_distance: np.ndarray, obstacle_distance: np.ndarray | None, held_until: np.ndarray,
                time: float, hands: Hands = NOBODY) -> tuple[np.ndarray, np.ndarray]:
        """Each seat's button ``(B,)`` from its own source, and the hold times ``(B,)`` [s]."""
        if len(self.policies) == 1:
            return self.policies[0][0].request(path_distance, obstacle_distance, held_until, time, hands)
        held_until = held_until.copy()
        pressed = np.zeros(len(path_distance), dtype=bool)
        for policy, members in self.policies:
            pressed[members], held_until[members] = policy.request(
                path_distance[members], None if obstacle_distance is None else obstacle_distance[members],
                held_until[members], time, _rows(hands, members))
        return pressed, held_until


@dataclass(frozen=True)
class SeatGroups:
    """Who serves which seats of a batch.

    Attributes:
        seats: one per wheelchair.
        disabilities: every disability the lap has seen, by the drivers' names (one no seat names any more
            keeps its state, in case a seat names it again).
        rows: ``(B,)`` bool per disability some seat names.
        everyone: per disability of ``rows``: whether it serves the whole batch (no row selection).
        assistant: the seats' assistants, with people's hands over them.
        help: the seats' help sources, with people's hands over them.
    """

    seats: tuple[Seat, ...]
    disabilities: dict[str, Disability]
    rows: dict[str, np.ndarray]
    everyone: dict[str, bool]
    assistant: PersonAssistant
    help: PersonHelp

    @property
    def assistants(self) -> SeatedAssistants:
        """The assistants beside the people's hands."""
        return self.assistant.beside


def group_seats(seats: Sequence[Seat], disabilities: Mapping[str, Disability],
                assistants: SeatedAssistants) -> SeatGroups:
    """:class:`SeatGroups` for ``seats``: ``disabilities`` must hold every one a seat names (see
    :func:`with_disabilities`), ``assistants`` serves them (:func:`assistant_groups`)."""
    seats = tuple(seats)
    rows = {name: np.array([s.driver == name for s in seats]) for name in disabilities}
    rows = {name: mask for name, mask in rows.items() if mask.any()}
    return SeatGroups(seats=seats, disabilities=dict(disabilities), rows=rows,
                      everyone={name: bool(mask.all()) for name, mask in rows.items()},
                      assistant=PersonAssistant(assistants), help=PersonHelp(SeatedHelp(policy_groups(seats))))


def with_disabilities(seats: Sequence[Seat], known: Mapping[str, Disability]) -> dict[str, Disability]:
    """``known`` and the catalogue's disability for every driver of ``seats`` it lacks (``get_disability``)."""
    found = dict(known)
    for seat in seats:
        if seat.driver != OPTIMAL and seat.driver not in found:
            found[seat.driver] = get_disability(seat.driver)
    return found
