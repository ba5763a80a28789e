"""What keeps the teleoperation server safe: the access token, message validation, rate limits and the links'
failsafes. Everything here is a pure function or a small class with the clock passed in, so it is tested
without a server.

- **Token**: a random token is made at start and printed in the page's URL; every *control* connection (a
  WebSocket that may send commands) must present it (:func:`token_matches`, :func:`require_token`). View-only
  connections need none and can send nothing that acts.
- **Validation**: every message is parsed strictly (:func:`parse_message`): JSON without NaN or infinity, a
  size limit, known fields of the right types; sticks are clamped to the joystick square (:func:`clamp_stick`)
  and a stick with a non-finite value is refused outright.
- **Rate**: a token bucket per connection (:class:`RateLimiter`) drops messages that come too often.
- **Failsafes** (:class:`LinkMonitor`): an input is *fresh* while it is younger than 300 ms, measured from when
  the server sent the newest tick the page had seen when it sent the input, so a page that lags is as stale as
  one that went quiet. A stale assistant loses its say (the driver keeps control); a stale driver stops the
  wheelchair.
"""

from __future__ import annotations

import hmac
import json
import math
import secrets
from collections.abc import Mapping
from dataclasses import dataclass

STALE_AFTER = 0.3  # [s] an input older than this no longer counts (issue 7: the 300 ms failsafes)
MAX_MESSAGE_BYTES = 4096  # a control message is a few dozen bytes; anything larger is refused unread


def new_token() -> str:
    """A fresh random access token (128 bits, URL-safe)."""
    return secrets.token_urlsafe(16)


def token_matches(presented: str | None, expected: str) -> bool:
    """Whether ``presented`` is the server's token (compared in constant time)."""
    if not presented or not isinstance(presented, str):
        return False
    return hmac.compare_digest(presented.encode(), expected.encode())


def require_token(expected: str):
    """A FastAPI dependency that accepts a request or WebSocket only with ``?token=`` equal to ``expected``.

    Use it on any route that can act (``Depends(require_token(token))``); it raises
    :class:`fastapi.WebSocketException` (policy violation, 1008) for a WebSocket and
    :class:`fastapi.HTTPException` (403) for an HTTP request, before anything else runs.
    """
    from fastapi import HTTPException, WebSocketException, status
    from starlette.requests import HTTPConnection

    def check(connection) -> None:
        if token_matches(connection.query_params.get("token"), expected):
            return
        if connection.scope["type"] == "websocket":
            raise WebSocketException(code=status.WS_1008_POLICY_VIOLATION, reason="a valid token is required")
        raise HTTPException(status_code=403, detail="a valid token is required")

    check.__annotations__["connection"] = HTTPConnection  # a real class (FastAPI injects it), not a string
    return check


def origin_allowed(origin: str | None, host: str | None) -> bool:
    """Whether a WebSocket's ``Origin`` header may connect to the server at ``host`` (the ``Host`` header).

    A browser names the page that opened the connection; a page served by another site (cross-site WebSocket
    hijacking: any site a person visits can try ``ws://127.0.0.1:8000``) is refused even before the token is
    looked at. Clients that are not browsers send no ``Origin`` and are judged by the token alone.
    """
    if origin is None:
        return True
    if not host:
        return False
    from urllib.parse import urlsplit

    parts = urlsplit(origin)
    return parts.scheme in ("http", "https") and parts.netloc.lower() == host.lower()


class MessageError(ValueError):
    """A message from a page that is malformed; it is dropped (and counted), never acted on."""


def _reject_constant(name: str):
    raise MessageError(f"{name} is not a number a page may send")


def clamp_stick(value) -> tuple[float, float]:
    """A ``[linear, angular]`` stick from a message, clamped to [-1, 1] on each axis.

    Raises:
        MessageError: not a pair of finite numbers (a NaN or infinite axis is refused, not clamped: it says
            the device or page is broken).
    """
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise MessageError(f"stick {value!r}: expected [linear, angular]")
    out = []
    for axis in value:
        if isinstance(axis, bool) or not isinstance(axis, (int, float)) or not math.isfinite(axis):
            raise MessageError(f"stick {value!r}: expected two finite numbers")
        out.append(min(1.0, max(-1.0, float(axis))))
    return out[0], out[1]


@dataclass(frozen=True)
class InputMessage:
    """A validated input from a control page (driver or assistant).

    Attributes:
        seen_tick: the newest tick the page had received when it sent this (for the lag failsafe).
        stick: ``(linear, angular)`` in [-1, 1].
        help: the driver's help button (``None``: not said).
        assistance: the driver's model-assistance switch (``None``: not said).
        takeover: the assistant's take-over button (``None``: not said).
    """

    seen_tick: int
    stick: tuple[float, float]
    help: bool | None = None
    assistance: bool | None = None
    takeover: bool | None = None


def _optional_bool(message: Mapping, key: str) -> bool | None:
    value = message.get(key)
    if value is None:
        return None
    if not isinstance(value, bool):
        raise MessageError(f"{key} {value!r}: expected true or false")
    return value


def parse_message(text: str | bytes) -> dict:
    """A page's message as a dict with a ``type``, parsed strictly (no NaN/Infinity, at most 4 KiB).

    Raises:
        MessageError: too large, not JSON, not an object, or without a string ``type``.
    """
    if len(text) > MAX_MESSAGE_BYTES:
        raise MessageError(f"message of {len(text)} bytes: at most {MAX_MESSAGE_BYTES}")
    try:
        message = json.loads(text, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as error:
        raise MessageError(f"not JSON: {error}") from None
    if not isinstance(message, dict) or not isinstance(message.get("type"), str):
        raise MessageError("expected a JSON object with a string 'type'")
    return message


def parse_input(message: Mapping) -> InputMessage:
    """An ``{"type": "input", ...}`` message as an :class:`InputMessage`.

    Raises:
        MessageError: a field of the wrong type or a non-finite stick.
    """
    tick = message.get("tick")
    if isinstance(tick, bool) or not isinstance(tick, int) or tick < -1:
        raise MessageError(f"tick {tick!r}: expected the newest tick number received (-1 before any)")
    return InputMessage(seen_tick=tick, stick=clamp_stick(message.get("stick")), help=_optional_bool(message, "help"),
                        assistance=_optional_bool(message, "assistance"),
                        takeover=_optional_bool(message, "takeover"))


class RateLimiter:
    """A token bucket: ``rate`` messages per second on average, bursts of up to ``burst``.

    Args:
        rate: [1/s] sustained messages per second allowed.
        burst: messages allowed at once (the bucket's size).

    Example:
        >>> limiter = RateLimiter(rate=2.0, burst=2)
        >>> [limiter.allow(0.0), limiter.allow(0.0), limiter.allow(0.0), limiter.allow(0.5)]
        [True, True, False, True]
    """

    def __init__(self, *, rate: float = 40.0, burst: int = 20):
        if not (rate > 0 and burst >= 1):
            raise ValueError(f"RateLimiter(rate={rate!r}, burst={burst!r}): expected rate > 0 and burst >= 1")
        self.rate, self.burst = float(rate), float(burst)
        self._tokens, self._last = float(burst), None
        self.dropped = 0

    def allow(self, now: float) -> bool:
        """Whether a message arriving at ``now`` [s] may be handled (else it is dropped and counted)."""
        if self._last is not None:
            self._tokens = min(self.burst, self._tokens + (now - self._last) * self.rate)
        self._last = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        self.dropped += 1
        return False


class LinkMonitor:
    """How fresh a control page's input is, for the 300 ms failsafes.

    The server notes when it sends each tick (:meth:`sent`); a page's input names the newest tick it had seen
    (:meth:`received`). The input's age at ``now`` is ``now`` minus the time that tick was sent: it grows when
    the page goes quiet *and* when the page falls behind the ticks, so one test covers a dropped and a lagging
    link. An input naming a tick the server has not sent (or has forgotten) is not fresh at all.

    Args:
        stale_after: [s] age from which the input no longer counts.
        memory: how many recent ticks' send times are kept.
    """

    def __init__(self, *, stale_after: float = STALE_AFTER, memory: int = 64):
        self.stale_after = float(stale_after)
        self.memory = int(memory)
        self._sent: dict[int, float] = {}
        self._newest_sent = -1
        self._stamp: float | None = None  # send time of the tick named by the newest input

    def sent(self, tick: int, now: float) -> None:
        """Tick ``tick`` went out at ``now`` [s]."""
        self._sent[tick] = now
        self._newest_sent = max(self._newest_sent, tick)
        self._sent.pop(tick - self.memory, None)

    def received(self, seen_tick: int, now: float) -> bool:
        """An input that had seen tick ``seen_tick`` arrived at ``now`` [s]; returns whether it counts."""
        if seen_tick > self._newest_sent:
            return False  # a tick from the future: a confused or forged page
        stamp = self._sent.get(seen_tick)
        if stamp is None:
            return False  # before any tick, or one too old to remember: stale either way
        if self._stamp is None or stamp >= self._stamp:
            self._stamp = stamp
        return True

    def age(self, now: float) -> float:
        """[s] age of the newest input at ``now`` (``inf`` before any)."""
        return math.inf if self._stamp is None else now - self._stamp

    def fresh(self, now: float) -> bool:
        """Whether the newest input still counts at ``now``."""
        return self.age(now) <= self.stale_after

    def forget(self) -> None:
        """The page left: nothing it sent counts any more."""
        self._stamp = None
