"""What keeps the teleoperation server safe: the access token, message validation, rate limits and the links'
failsafes. Everything here is a pure function or a small class with the clock passed in, so it is tested
without a server.

- **Hosts**: every request and WebSocket must name the server in its ``Host`` (loopback, ``--host``,
  ``--allow-host``) and a browser's ``Origin`` must be a page of one of those names on the same port
  (:class:`AllowedHosts`, :class:`HostGuard`): against DNS rebinding and cross-site WebSocket hijacking.
- **Token**: a random token is made at start and printed in the page's URL; every *control* connection (a
  WebSocket that may send commands) and every route that acts or reveals anything must present it
  (:func:`token_matches`, :func:`presented_token`, :func:`require_token`). View-only connections need none and
  can send nothing that acts.
- **Validation**: every message is parsed strictly (:func:`parse_message`, :func:`parse_json`): JSON without NaN
  or infinity, a size limit in bytes, known fields of the right types; sticks are clamped to the joystick
  square (:func:`clamp_stick`) and a stick with a non-finite value is refused outright.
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
import re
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
    """A FastAPI dependency that accepts a request or WebSocket only with its token (:func:`presented_token`)
    equal to ``expected``.

    Use it on any route that can act (``Depends(require_token(token))``); it raises
    :class:`fastapi.WebSocketException` (policy violation, 1008) for a WebSocket and
    :class:`fastapi.HTTPException` (403) for an HTTP request, before anything else runs.
    """
    from fastapi import HTTPException, WebSocketException, status
    from starlette.requests import HTTPConnection

    def check(connection) -> None:
        if token_matches(presented_token(connection), expected):
            return
        if connection.scope["type"] == "websocket":
            raise WebSocketException(code=status.WS_1008_POLICY_VIOLATION, reason="a valid token is required")
        raise HTTPException(status_code=403, detail="a valid token is required")

    check.__annotations__["connection"] = HTTPConnection  # a real class (FastAPI injects it), not a string
    return check


LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")  # plus every address of 127.0.0.0/8


def is_loopback(name: str) -> bool:
    """Whether ``name`` (a host name or address, without a port) reaches this machine only: ``localhost``,
    ``::1`` or any address of 127.0.0.0/8.

    Example:
        >>> [is_loopback(n) for n in ("localhost", "127.0.0.2", "::1", "0.0.0.0", "192.168.1.4", "example.org")]
        [True, True, True, False, False, False]
    """
    import ipaddress

    name = name.strip().strip("[]").rstrip(".").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


def host_name(header: str | None) -> str | None:
    """The name in a ``Host`` header (``name``, ``name:port``, ``[v6]`` or ``[v6]:port``), lower case and
    without a trailing dot; ``None`` when the header is missing or malformed.

    Example:
        >>> host_name("LocalHost.:8000"), host_name("[::1]:8000"), host_name("a b"), host_name(None)
        ('localhost', '::1', None, None)
    """
    if not header or len(header) > 255:
        return None
    header = header.strip().lower()
    if header.startswith("["):
        end = header.find("]")
        if end < 0 or not re.fullmatch(r"(:\d{1,5})?", header[end + 1:]):
            return None
        name = header[1:end]
    else:
        name, _, port = header.partition(":")
        if port and not port.isdigit():
            return None
    name = name.rstrip(".")
    if not name or not re.fullmatch(r"[a-z0-9._:-]+", name):
        return None
    return name


class AllowedHosts:
    """The names a server answers to (against DNS rebinding): the loopback names and addresses, plus the names
    given (what ``--host`` names, and ``--allow-host``). A request whose ``Host`` is another name came through a
    name an attacker controls, even if it reached this machine.

    Args:
        names: extra host names or addresses (``0.0.0.0`` and ``::``, "every interface", add nothing: a
            request names the address it reached, so list those with ``--allow-host``).

    Example:
        >>> hosts = AllowedHosts(["wheelchair-lab.local"])
        >>> [hosts.allows(h) for h in ("127.0.0.1:8000", "wheelchair-lab.local", "evil.example:8000")]
        [True, True, False]
    """

    def __init__(self, names=()):
        extra = {host_name(str(n)) for n in names} - {None, "0.0.0.0", "::"}
        self.names = frozenset(extra)

    @classmethod
    def for_listening(cls, host: str, extra=()) -> AllowedHosts:
        """The names a server listening on ``host`` answers to: the loopback names, ``host`` itself, ``extra``,
        and, listening on every interface (``0.0.0.0``, ``::``), this machine's host name."""
        import socket

        names = [host, *extra]
        if host in ("0.0.0.0", "::", ""):
            names += [socket.gethostname(), socket.getfqdn()]
        return cls(names)

    def allows(self, host: str | None) -> bool:
        """Whether a ``Host`` header names this server."""
        name = host_name(host)
        return name is not None and (is_loopback(name) or name in self.names)

    def origin_allowed(self, origin: str | None, host: str | None) -> bool:
        """Whether a browser's ``Origin`` header is a page of this server, reached at ``host`` (the ``Host``
        header): one of the allowed names, on the same port. A page of any other site or of another server of
        this machine, or an opaque ``null`` origin, may not connect (cross-site WebSocket hijacking, DNS
        rebinding). Clients that are not browsers send no ``Origin`` and are judged by the Host and the token
        alone."""
        if origin is None:
            return True
        from urllib.parse import urlsplit

        try:
            parts = urlsplit(origin)
            default = {"http": 80, "https": 443}.get(parts.scheme)
            port = parts.port or default
        except ValueError:
            return False
        if default is None or not self.allows(parts.netloc):
            return False
        host_port = (host or "").rpartition("]")[2].rpartition(":")[2]
        return port == (int(host_port) if host_port.isdigit() else default)

    def describe(self) -> str:
        """The allowed names, for an error message."""
        return ", ".join(["localhost", "127.0.0.0/8", "::1", *sorted(self.names)])


WS_REFUSED = 4403  # close codes of a WebSocket refused after its accept, so that a page can read why
WS_NOT_FOUND = 4404
WS_CONFLICT = 4409


class HostGuard:
    """ASGI middleware that refuses, before any route runs, a request or WebSocket whose ``Host`` is not one
    of ``hosts`` (HTTP 421) or whose ``Origin`` is a page of another site (HTTP 403). A refused WebSocket is
    accepted and at once closed with code 4403 and the reason, since a browser shows a page nothing of a
    refused handshake.

    Args:
        app: the ASGI app to guard.
        hosts: the names the server answers to.
    """

    def __init__(self, app, hosts: AllowedHosts):
        self.app, self.hosts = app, hosts

    async def __call__(self, scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = {}
        for key, value in scope.get("headers", ()):
            headers.setdefault(key.decode("latin-1").lower(), value.decode("latin-1"))
        host, origin = headers.get("host"), headers.get("origin")
        if not self.hosts.allows(host):
            status, reason = 421, (f"Host {host!r} is not a name of this server ({self.hosts.describe()}): open "
                                   "the URL the server printed, or start it with --allow-host NAME")
        elif not self.hosts.origin_allowed(origin, host):
            status, reason = 403, f"pages of another site ({origin!r}) may not use this server"
        else:
            return await self.app(scope, receive, send)
        if scope["type"] == "websocket":
            message = await receive()
            if message["type"] == "websocket.connect":
                await send({"type": "websocket.accept"})
                await send({"type": "websocket.close", "code": WS_REFUSED, "reason": close_reason(reason)})
            return None
        body = json.dumps({"detail": reason}).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})
        return None


def close_reason(text: str) -> str:
    """``text`` cut to the 123 bytes (UTF-8) a WebSocket close frame's reason may hold."""
    return text.encode()[:123].decode(errors="ignore")


def presented_token(connection) -> str | None:
    """The token a request or WebSocket presents: the ``X-Lad-Token`` header or the ``token`` query parameter
    (browsers cannot set headers on a WebSocket)."""
    return connection.headers.get("x-lad-token") or connection.query_params.get("token")


def install_json_errors(app) -> None:
    """Make ``app`` answer a request that fails FastAPI's validation (a path parameter of the wrong type, say)
    with 422 and what was wrong, without echoing the input: an echoed ``1e400`` or NaN cannot be written as
    JSON, and FastAPI's default handler then fails with a 500."""
    from fastapi.exceptions import RequestValidationError
    from fastapi.responses import JSONResponse

    async def invalid(_request, error: RequestValidationError):
        found = [{"loc": [str(part) for part in e.get("loc", ())], "msg": str(e.get("msg", ""))}
                 for e in error.errors()]
        return JSONResponse({"detail": found}, status_code=422)

    app.add_exception_handler(RequestValidationError, invalid)


def origin_allowed(origin: str | None, host: str | None, hosts: AllowedHosts | None = None) -> bool:
    """Whether a request with this ``Origin`` and ``Host`` may reach the server: the Host must be one of
    ``hosts`` (default: the loopback names) and so must the Origin's (Origin equal to Host is not enough: with DNS
    rebinding both are the attacker's name)."""
    hosts = hosts or AllowedHosts()
    return hosts.allows(host) and hosts.origin_allowed(origin, host)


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


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):  # 1e400 is a JSON number that Python reads as infinity
        raise MessageError(f"{text} is not a finite number")
    return value


def parse_json(data: str | bytes, *, limit: int = MAX_MESSAGE_BYTES):
    """A JSON document parsed strictly: at most ``limit`` bytes (UTF-8; a ``str`` is counted as its encoding),
    no NaN, Infinity or numbers too large to be finite, nesting no deeper than Python's recursion allows.

    Raises:
        MessageError: too large, not UTF-8 or not such JSON.
    """
    size = len(data.encode("utf-8", "surrogatepass")) if isinstance(data, str) else len(data)
    if size > limit:
        raise MessageError(f"message of {size} bytes: at most {limit}")
    try:
        return json.loads(data, parse_constant=_reject_constant, parse_float=_finite_float)
    except MessageError:
        raise
    except (ValueError, RecursionError) as error:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise MessageError(f"not JSON: {error}") from None


def parse_message(text: str | bytes) -> dict:
    """A page's message as a dict with a ``type``, parsed strictly (:func:`parse_json`: at most 4 KiB in bytes).

    Raises:
        MessageError: too large, not JSON, not an object, or without a string ``type``.
    """
    message = parse_json(text)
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
        """Whether the newest input still counts at ``now`` (it is younger than ``stale_after``)."""
        return self.age(now) < self.stale_after

    def deadline(self) -> float | None:
        """[s] the moment the newest input stops counting (``None`` before any)."""
        return None if self._stamp is None else self._stamp + self.stale_after

    def forget(self) -> None:
        """The page left: nothing it sent counts any more."""
        self._stamp = None
