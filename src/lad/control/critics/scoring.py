"""The critics' *score* and *debrief* steps: every critic of a :func:`~lad.control.critics.base.critic_table`
called on one rollout.

Each function here is plain Python (what it computes, callable on its own) and, through ``@overload``, a numba
implementation that the DWA kernel calls. The numba one is written for the table's record type: its fields
name the critics, so the implementation is a straight sequence of calls, one per critic, each critic inlined
into it (a function pointer per critic would cost the kernel about 0.5 ms a call to hand over). The
implementations are not inlined into the kernel themselves: inlined at numba's IR level (``@overload(...,
inline="always")``) they made ``DWAController.compute`` slower (about 75 against 42 us a call in two of three
side-by-side runs on a loaded machine); compiled as functions of their own they cost about what the
hand-written calls did. numba caches the kernel
for each table type, so a critic added in its own file compiles the kernel once, the first time a controller
weights it.
"""

from __future__ import annotations

import numpy as np
from numba.core.errors import TypingError
from numba.extending import overload

from lad.control.critics.base import CRITIC_REGISTRY, Critic, Rollout


def critics_of(names) -> list[Critic]:
    """The registered critics a table's field ``names`` list (each critic's weight field is its bare name)."""
    return [CRITIC_REGISTRY.get(name) for name in names if "__" not in name]


def _parameters(row, critic: Critic):
    return critic.params(*(row[f"{critic.name}__{name}"] for name in critic.params._fields))


def score_critics(table: np.ndarray, rollout: Rollout, raw: np.ndarray) -> float:
    """The weighted sum of every critic's score of ``rollout``: ``sum(weight * score(rollout, params))`` in the
    table's order, each unweighted score written to ``raw (C,)``.

    Args:
        table: ``(1,)`` record array from :func:`~lad.control.critics.base.critic_table`.
        rollout: the sample to score.
        raw: ``(C,)`` float64 output, one score per critic of the table.
    """
    row = table[0]
    critics = critics_of(table.dtype.names)
    for k, critic in enumerate(critics):
        raw[k] = critic.score(rollout, _parameters(row, critic))
    total = 0.0
    for k, critic in enumerate(critics):
        total += row[critic.name] * raw[k]
    return total


def score_forward_critics(table: np.ndarray, rollout: Rollout, costs: np.ndarray) -> None:
    """Write the scores of the critics that read the forward point (``uses_forward_point``) of ``rollout`` to
    their places in ``costs (C,)``; the others' are left as they are."""
    row = table[0]
    for k, critic in enumerate(critics_of(table.dtype.names)):
        if critic.uses_forward_point:
            costs[k] = critic.score(rollout, _parameters(row, critic))


def forward_point_weighted(table: np.ndarray) -> bool:
    """Whether a critic that reads the forward point has a non-zero weight (then every sample needs it)."""
    row = table[0]
    return any(critic.uses_forward_point and row[critic.name] != 0.0 for critic in critics_of(table.dtype.names))


def _compile(source: list[str], critics: list[Critic]):
    """The function ``source`` defines, with ``score_k`` and ``params_k`` bound to critic ``k``'s."""
    scope = {}
    for k, critic in enumerate(critics):
        scope[f"score_{k}"], scope[f"params_{k}"] = critic.score, critic.params
    exec("\n".join(source), scope)  # noqa: S102 (source built here from registered names)
    return scope["impl"]


def _table_critics(table) -> list[Critic]:
    """The critics of a table's numba type, checked against their registered parameters."""
    names = list(getattr(getattr(table, "dtype", None), "fields", None) or ())
    if not names:
        raise TypingError(f"a critic table is a (1,) record array from critic_table(), got {table}")
    critics = critics_of(names)
    expected = [field for c in critics for field in (c.name, *(f"{c.name}__{p}" for p in c.params._fields))]
    if expected != names:
        raise TypingError(f"critic table fields {names} do not match the registered critics' {expected}")
    return critics


def _call(k: int, critic: Critic) -> str:
    args = ", ".join(f"row.{critic.name}__{name}" for name in critic.params._fields)
    return f"score_{k}(rollout, params_{k}({args}))"


@overload(score_critics)
def _score_critics_kernel(table, rollout, raw):
    critics = _table_critics(table)
    source = ["def impl(table, rollout, raw):", "    row = table[0]"]
    source += [f"    raw[{k}] = {_call(k, c)}" for k, c in enumerate(critics)]
    source += ["    total = 0.0"] + [f"    total += row.{c.name} * raw[{k}]" for k, c in enumerate(critics)]
    return _compile([*source, "    return total"], critics)


@overload(score_forward_critics)
def _score_forward_critics_kernel(table, rollout, costs):
    critics = _table_critics(table)
    source = ["def impl(table, rollout, costs):", "    row = table[0]"]
    source += [f"    costs[{k}] = {_call(k, c)}" for k, c in enumerate(critics) if c.uses_forward_point]
    return _compile([*source, "    return None"], critics)


@overload(forward_point_weighted)
def _forward_point_weighted_kernel(table):
    critics = _table_critics(table)
    tests = [f"row.{c.name} != 0.0" for c in critics if c.uses_forward_point]
    return _compile(["def impl(table):", "    row = table[0]", f"    return {' or '.join(tests) or 'False'}"],
                    critics)
