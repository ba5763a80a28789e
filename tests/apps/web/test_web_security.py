"""The server's safety pieces as pure functions: token, message validation, rate limit, failsafe links, pacing."""

import json
import math

import pytest

from lad.apps.web.pacing import TickClock
from lad.apps.web.security import (
    STALE_AFTER,
    LinkMonitor,
    MessageError,
    RateLimiter,
    clamp_stick,
    new_token,
    origin_allowed,
    parse_input,
    parse_message,
    token_matches,
)


def test_tokens_are_random_and_must_match_exactly():
    token = new_token()
    assert len(token) >= 20 and token != new_token()
    assert token_matches(token, token)
    for wrong in (None, "", token[:-1], token + "x", token.upper() if token.upper() != token else "x"):
        assert not token_matches(wrong, token)


def test_sticks_are_clamped_and_non_finite_ones_refused():
    assert clamp_stick([2.0, -3.5]) == (1.0, -1.0)
    assert clamp_stick([0.25, -0.5]) == (0.25, -0.5)
    for bad in ([math.nan, 0.0], [math.inf, 0.0], [0.1], "up", [True, 0.0], [0.1, None]):
        with pytest.raises(MessageError):
            clamp_stick(bad)


def test_messages_are_parsed_strictly():
    assert parse_message('{"type": "ping"}') == {"type": "ping"}
    for bad in ('{"type": "input", "stick": [NaN, 0]}', '{"stick": [Infinity, 0], "type": "input"}', "[1, 2]",
                "not json", '{"no": "type"}', json.dumps({"type": "input", "pad": "x" * 5000})):
        with pytest.raises(MessageError):
            parse_message(bad)
    message = parse_input({"type": "input", "tick": 7, "stick": [5, -0.5], "help": True})
    assert message.seen_tick == 7 and message.stick == (1.0, -0.5) and message.help is True
    for bad in ({"tick": "7", "stick": [0, 0]}, {"tick": 1, "stick": [0, 0], "help": "yes"},
                {"tick": True, "stick": [0, 0]}):
        with pytest.raises(MessageError):
            parse_input(bad)


def test_rate_limiter_drops_what_comes_too_often():
    limiter = RateLimiter(rate=10.0, burst=5)
    allowed = sum(limiter.allow(0.001 * k) for k in range(100))  # 100 messages in 0.1 s
    assert 5 <= allowed <= 7 and limiter.dropped == 100 - allowed
    assert limiter.allow(10.0)  # the bucket refills


def test_a_link_goes_stale_when_quiet_or_when_it_lags():
    link = LinkMonitor()
    assert not link.fresh(0.0)  # nothing received yet
    link.sent(0, now=0.0)
    assert link.received(0, now=0.01)
    assert link.fresh(STALE_AFTER - 0.01) and not link.fresh(STALE_AFTER + 0.01)  # quiet
    # A page that keeps sending but has seen only an old tick lags: its input is as old as that tick.
    for k in range(1, 10):
        link.sent(k, now=0.1 * k)
    assert link.received(2, now=0.9)
    assert not link.fresh(0.9)
    assert link.received(9, now=0.91) and link.fresh(0.95)


def test_a_link_refuses_ticks_it_never_sent():
    link = LinkMonitor(memory=4)
    for k in range(10):
        link.sent(k, now=0.1 * k)
    assert not link.received(11, now=1.0)  # from the future
    assert not link.received(2, now=1.0)  # forgotten: too old to count
    assert not link.fresh(1.0)
    link.forget()
    assert math.isinf(link.age(1.0))


def test_tick_clock_keeps_its_schedule_through_an_overrun():
    clock = TickClock(0.1, start=0.0)
    deadlines = []
    now = 0.0
    for k in range(30):
        now = max(now, clock.deadline)
        deadlines.append(clock.deadline)
        now += 0.35 if k == 5 else 0.01  # one tick overruns by 3.5 periods
        clock.advance(now)
    assert deadlines == pytest.approx([0.1 * k for k in range(30)])  # no drift: the schedule is kept
    clock.advance(10.0)  # a long stall restarts the schedule instead of a burst of catch-up ticks
    assert clock.delay(10.0) <= 0.1 and clock.skipped > 0


def test_pages_of_other_sites_may_not_connect():
    assert origin_allowed("http://127.0.0.1:8000", "127.0.0.1:8000")
    assert origin_allowed(None, "127.0.0.1:8000")  # not a browser: the token decides
    for origin in ("http://evil.example", "http://127.0.0.1:9999", "null", "file://", "http://127.0.0.1:8000.evil"):
        assert not origin_allowed(origin, "127.0.0.1:8000")
