"""Real-time pacing of the server's ticks: 10 per second on a fixed schedule.

Deadlines are ``start + k * period``: a tick that overruns delays only itself (the next one starts at once and
the one after is back on the schedule), so the rate does not drift. After a long stall (longer than
``max_behind``) the schedule restarts from now instead of firing a burst of catch-up ticks.
"""

from __future__ import annotations


class TickClock:
    """A fixed-rate schedule of tick deadlines, on a clock the caller reads (seconds, monotonic).

    Args:
        period: [s] between ticks.
        start: [s] the first tick's deadline.
        max_behind: [s] how late the schedule may fall before it restarts from now.

    Example:
        A tick at 0 s overruns to 0.25 s; the next two start at once, the third is back on the schedule:

        >>> clock = TickClock(0.1, start=0.0)
        >>> clock.advance(0.25), clock.delay(0.25), clock.advance(0.26), clock.delay(0.26)
        (0, 0.0, 0, 0.0)
        >>> clock.advance(0.27), round(clock.delay(0.27), 3)
        (0, 0.03)
    """

    def __init__(self, period: float, *, start: float, max_behind: float = 1.0):
        if not period > 0:
            raise ValueError(f"TickClock period {period!r}: expected a positive number of seconds")
        self.period, self.max_behind = float(period), float(max_behind)
        self.deadline = float(start)
        self.skipped = 0

    def delay(self, now: float) -> float:
        """[s] to wait at ``now`` before the next tick is due (0 when it is due or late)."""
        return max(0.0, self.deadline - now)

    def restart(self, now: float) -> None:
        """A tick is due at once (an event, not the schedule): the schedule starts again from ``now``."""
        self.deadline = float(now)

    def advance(self, now: float) -> int:
        """A tick was done at ``now``: the next deadline is one period after the last one. Returns how many
        deadlines were skipped because the schedule fell more than ``max_behind`` behind (usually 0)."""
        self.deadline += self.period
        late = now - self.deadline
        if late > self.max_behind:
            skipped = int(late // self.period)
            self.deadline += skipped * self.period
            self.skipped += skipped
            return skipped
        return 0
