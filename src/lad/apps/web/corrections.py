"""A person correcting a learned assistant in ``lad serve --corrections DIR`` (interactive imitation with people,
issue 19): who leads each tick, the takeover spans of each bag, and the running burden.

The learned assistant sits in the assistant's seat and helps the driver as it would alone. The person at the
assistant's page watches, and takes over by *moving their stick* (or by switching *Take over* on: T or the
gamepad's first button, which holds the lead with the stick at rest, to stop the chair); they hand back by
letting go. Who leads is decided by the overseer's takeover rule for a person
(:meth:`lad.triad.overseer.TakeoverRule.for_person`): at once on engaging, back to the model after 0.2 s at rest.
While the person leads, their stick drives on both axes (the take-over arbitration), so the bag's assistant
stick is theirs exactly during the corrections, as in a simulated correction round.

Every bag of ``DIR`` the person corrected is listed in ``DIR/corrections.json`` with its spans, in the format
:mod:`lad.data.corrections` reads (``lad corrections retrain DIR``): a span runs from the first tick the person
led to the last tick they were engaged (the 0.2 s grace after letting go is the model's again, not a correction).
The file is rewritten (atomically) whenever a span ends and whenever a bag closes.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lad.core.errors import DatasetError, InputError
from lad.data.corrections import CONTEXT, CORRECTIONS_FILE, read_corrections, write_corrections
from lad.triad.overseer import TakeoverRule, burden

_ONE = np.ones(1, dtype=bool)
log = logging.getLogger("lad.serve")


@dataclass
class _Span:
    start: float  # [s] the tick the person took over (lap time)
    engaged: float  # [s] the last tick they were engaged so far


class CorrectionRecorder:
    """The corrections of one ``lad serve --corrections DIR``.

    Args:
        directory: where the bags and ``corrections.json`` go (created if missing). A ``corrections.json``
            already there (an earlier serve of the same round) is kept and added to.
        round_index: the correction round (1: corrections of a model trained offline).
        model: the ``model:RUN`` assistant being corrected (it stays in the assistant's seat).
        rule: who leads (default :meth:`TakeoverRule.for_person`).
        weight: the factor on the corrections' sample weights.
        context: [s] history kept before each correction at weight 0.

    Raises:
        InputError: the directory cannot be written, or holds corrections of another round.
    """

    def __init__(self, directory: str | Path, *, round_index: int, model: str, rule: TakeoverRule | None = None,
                 weight: float = 1.0, context: float = CONTEXT):
        self.directory, self.round, self.model = Path(directory), int(round_index), model
        self.rule = rule or TakeoverRule.for_person()
        self.weight, self.context = float(weight), float(context)
        if self.round < 1:
            raise InputError("lad serve", "--round", round_index, "1 or more (round 0 is the offline model)")
        self.spans: dict[str, list[list[float]]] = {}
        if (self.directory / CORRECTIONS_FILE).is_file():
            try:
                found = read_corrections(self.directory)
            except DatasetError as error:
                raise InputError("lad serve", "--corrections", str(self.directory),
                                 f"a directory of corrections ({error})") from None
            if found["round"] != self.round:
                raise InputError("lad serve", "--corrections", str(self.directory),
                                 f"a directory for round {self.round} (it holds round {found['round']}'s "
                                 f"corrections: choose a new directory, or --round {found['round']})")
            self.spans = {bag: [list(map(float, s)) for s in spans] for bag, spans in found["bags"].items()}
        self.error: str | None = None  # why corrections.json could not be written last time (a full disk)
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            self._write(strict=True)
        except OSError as error:
            reason = error.strerror or str(error)
            raise InputError("lad serve", "--corrections", str(self.directory),
                             f"a directory this user may write ({reason})") from None
        self.leading = False
        self._engaged = False
        self._timer = np.zeros(1)
        self._span: _Span | None = None
        self.bag: str | None = None
        self._bag_start: float | None = None  # [s] the bag's first tick (its spans count from there)
        self.driven_s = self.takeover_s = 0.0  # [s] this serve's driving time and the part the person led
        self.takeovers = 0
        self.recorded = 0  # spans recorded by this serve

    def bags_into(self, record: str | Path | None) -> Path:
        """Where the bags go: the corrections' directory (``record``, ``--record``, must be it or ``None``)."""
        if record is not None and Path(record).resolve() != self.directory.resolve():
            raise InputError("lad serve", "--record", str(record), f"no --record, or the --corrections directory "
                             f"{self.directory} (the corrections' bags go there)")
        return self.directory

    # -- each tick ------------------------------------------------------------------------------------
    def lead(self, engaged: bool) -> bool:
        """Whether the person leads this tick, given whether they are engaged (stick off rest or take-over on,
        on a fresh link). Call once per tick, before it is stepped."""
        taken, self._timer = self.rule.step(_ONE if engaged else ~_ONE, _ONE if self.leading else ~_ONE,
                                            self._timer)
        if taken[0] and not self.leading:
            self.takeovers += 1
        self.leading, self._engaged = bool(taken[0]), bool(engaged)
        return self.leading

    def ticked(self, time: float, moving: bool) -> None:
        """The tick at lap time ``time`` [s] was stepped with :meth:`lead`'s answer; ``moving``: the chair
        moved or was commanded to (driving time)."""
        dt = self.rule.dt
        if self.bag is not None and self._bag_start is None:
            self._bag_start = time
        if moving or self.leading:
            self.driven_s += dt
        if self.leading:
            self.takeover_s += dt
            if self._span is None:
                self._span = _Span(time, time)
            if self._engaged:
                self._span.engaged = time
        elif self._span is not None:
            self._end_span()

    def _end_span(self) -> None:
        span, self._span = self._span, None
        if self.bag is None or self._bag_start is None:
            return
        self.spans.setdefault(self.bag, []).append([round(span.start - self._bag_start, 6),
                                                    round(span.engaged - self._bag_start, 6)])
        self.recorded += 1
        self._write()

    # -- bags -----------------------------------------------------------------------------------------
    def open_bag(self, name: str) -> None:
        """Bag ``name`` of the directory starts recording with the next tick."""
        self.bag, self._bag_start = name, None
        self.spans.setdefault(name, [])
        self._write()

    def close_bag(self, *, kept: bool) -> None:
        """The bag closed; ``kept``: it stays in the directory (a run in which the chair never moved is not)."""
        if self.bag is None:
            return
        if self._span is not None:
            self._end_span()
        if not kept:
            self.spans.pop(self.bag, None)
        self.bag, self._bag_start = None, None
        self.leading, self._timer = False, np.zeros(1)
        self._write()

    def _write(self, *, strict: bool = False) -> None:
        """Rewrite ``corrections.json``; a failure (a full disk) is kept in :attr:`error` for the pages, and the
        next write tries again with every span (``strict``: raise it instead)."""
        try:
            write_corrections(self.directory, self.spans, round_index=self.round, weight=self.weight,
                              context=self.context)
        except OSError as error:
            if strict:
                raise
            self.error = f"{CORRECTIONS_FILE}: {error.strerror or error}"
            log.error("cannot write %s: %s; the spans stay in memory and the next write tries again",
                      self.directory / CORRECTIONS_FILE, error.strerror or error)
            return
        self.error = None

    def summary(self) -> str:
        """One line for the end of a serve: what was recorded, the burden, and the next step."""
        fraction, per_minute = burden(self.driven_s, self.takeover_s, self.takeovers)
        load = (f" ({fraction:.1%} of the time, {per_minute:.2f} takeovers/min)" if math.isfinite(fraction) else "")
        run = self.model[len("model:"):]
        return (f"corrections: {self.recorded} of round {self.round} ({self.takeover_s:.1f} s taken over of "
                f"{self.driven_s / 60:.1f} min driven{load}) in {self.directory / CORRECTIONS_FILE}; the next model: "
                f"lad corrections retrain {self.directory} --base BAGS --model {run} --out OUT")

    # -- for the pages --------------------------------------------------------------------------------
    def status(self) -> dict:
        """Who leads and the burden so far, for the tick messages (times in seconds)."""
        fraction, per_minute = burden(self.driven_s, self.takeover_s, self.takeovers)
        finite = lambda x: round(x, 4) if math.isfinite(x) else None  # noqa: E731
        return {"lead": "person" if self.leading else "model", "round": self.round,
                "driven_s": round(self.driven_s, 1), "takeover_s": round(self.takeover_s, 1),
                "takeovers": self.takeovers, "fraction": finite(fraction), "per_minute": finite(per_minute),
                "corrections": self.recorded, "error": self.error}
