"""``lad serve``'s web server: FastAPI pages and WebSockets around a :class:`~lad.apps.web.runtime.Teleop`.

The simulation runs in the server, 10 ticks a second on real time (:class:`~lad.apps.web.pacing.TickClock`);
pages connect over WebSocket and get each tick as JSON:

- ``/ws/driver?token=…`` and ``/ws/assistant?token=…``: the control connections (without the token they are
  accepted and closed at once with code 4403 and the reason); they send ``input`` (stick and buttons), ``roles``
  and ``new_run`` messages;
- ``/ws/view``: view-only (no token); whatever it sends is read and dropped;
- ``GET /api/status``: the tick, rate, roles and counts; with the token also the bags' paths.

Every request and WebSocket must name this server in its ``Host`` (the loopback names, plus ``--host`` and
``--allow-host``), and a browser's must come from a page of one of those names (its ``Origin``):
:class:`~lad.apps.web.security.HostGuard`, against DNS rebinding and cross-site WebSocket hijacking.

The failsafes act at the moment an input goes stale, not at the next tick: each counted input (re)arms a timer
at its deadline (:meth:`~lad.apps.web.runtime.Teleop.stale_at`), and the timer runs a tick at once, which
stops the wheelchair (or takes the assistant's say away) and sends that tick to the pages.

Every page is a static file of the package (``static/``): nothing is fetched from the internet. A slow page
never holds up the ticks: each connection has a short queue and loses its oldest messages first.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from lad.apps.web.pacing import TickClock
from lad.apps.web.runtime import MAP_EVERY, Teleop
from lad.apps.web.security import (
    WS_REFUSED,
    AllowedHosts,
    HostGuard,
    MessageError,
    RateLimiter,
    close_reason,
    install_json_errors,
    parse_input,
    parse_message,
    presented_token,
    token_matches,
)
from lad.core.errors import LadError

STATIC = Path(__file__).parent / "static"
PAGES = {"/": "index.html", "/driver": "driver.html", "/assistant": "assistant.html",
         "/view": "assistant.html"}  # the view page is the assistant's without controls (assistant.js)
QUEUE = 8  # messages waiting for a page before its oldest are dropped
NEW_RUN_RATE, NEW_RUN_BURST = 1.0, 3  # [1/s] new runs and changes of roles (each opens a bag when recording)
log = logging.getLogger("lad.serve")


@dataclass(eq=False)
class Client:
    """One connected page."""

    id: int
    role: str  # "driver", "assistant" or "view"
    queue: asyncio.Queue = field(default_factory=lambda: asyncio.Queue(maxsize=QUEUE))
    dropped: int = 0

    def offer(self, text: str) -> None:
        """Queue ``text``; a full queue loses its oldest message."""
        if self.queue.full():
            self.queue.get_nowait()
            self.dropped += 1
        self.queue.put_nowait(text)


class Hub:
    """The connected pages and the tick loop that feeds them."""

    def __init__(self, teleop: Teleop):
        self.teleop = teleop
        self.clients: dict[int, Client] = {}
        self._ids = itertools.count(1)
        self.task: asyncio.Task | None = None
        self.errors = 0  # ticks that raised
        self.rate_limited = 0  # control messages dropped for coming too often
        self.runs = RateLimiter(rate=NEW_RUN_RATE, burst=NEW_RUN_BURST)  # shared by every control page
        self.wake = asyncio.Event()  # set by a failsafe timer: tick now
        self._due = -math.inf  # [s] the deadline that set it
        self._timers: dict[str, asyncio.TimerHandle] = {}

    def arm_failsafe(self, seat: str) -> None:
        """(Re)arm the seat's failsafe timer at its newest input's deadline (call after each counted input)."""
        deadline = self.teleop.stale_at(seat)
        old = self._timers.pop(seat, None)
        if old is not None:
            old.cancel()
        loop = asyncio.get_running_loop()
        if deadline is not None and deadline > loop.time():  # one already past is the ticks' to see
            self._timers[seat] = loop.call_at(deadline, self._deadline_passed, deadline)

    def _deadline_passed(self, deadline: float) -> None:
        self._due = max(self._due, deadline)
        self.wake.set()

    def join(self, role: str) -> Client:
        client = Client(next(self._ids), role)
        self.clients[client.id] = client
        return client

    def leave(self, client: Client) -> None:
        self.clients.pop(client.id, None)
        if client.role in ("driver", "assistant"):
            self.teleop.release(client.role, client.id)

    def broadcast(self, text: str, roles: Iterable[str] = ("driver", "assistant", "view")) -> None:
        roles = set(roles)
        for client in list(self.clients.values()):
            if client.role in roles:
                client.offer(text)

    async def run(self) -> None:
        """Tick at the lap's rate until cancelled."""
        loop = asyncio.get_running_loop()
        teleop = self.teleop
        clock = TickClock(teleop.lap.dt, start=loop.time())
        while True:
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(self.wake.wait(), clock.delay(loop.time()))
            now = loop.time()
            if self.wake.is_set():  # a failsafe's deadline: this tick stops the wheelchair, then on schedule again
                self.wake.clear()
                now = max(now, self._due)  # asyncio may run a timer up to its clock's resolution early
                clock.restart(now)
            try:
                tick = teleop.tick(now)
                messages = teleop.tick_messages(tick)
                for client in list(self.clients.values()):
                    client.offer(messages["driver" if client.role == "driver" else "assistant"])
                teleop.sent(tick, loop.time())
                if tick.index % MAP_EVERY == 0:
                    picture = teleop.map_message()
                    if picture is not None:
                        self.broadcast(picture, ("assistant", "view"))
            except Exception:  # a bug in one tick must not end the server: log it and go on ticking
                self.errors += 1
                log.exception("tick failed")
            clock.advance(loop.time())

    def status(self, *, private: bool = False) -> dict:
        """The server's state; ``private`` (the token was shown) adds the paths of the bags."""
        teleop = self.teleop
        roles = [c.role for c in self.clients.values()]
        out = {"tick": -1 if teleop.last is None else teleop.last.index, "rate": round(teleop.tick_rate(), 3),
               "roles": teleop.roles.as_dict(), "viewers": roles.count("view"), "drivers": roles.count("driver"),
               "assistants": roles.count("assistant"), "recording": teleop.recording, "bags": len(teleop.bags),
               "dropped_bags": teleop.dropped_bags, "errors": self.errors, "rate_limited": self.rate_limited,
               "failsafe": teleop.failsafe, "recording_error": teleop.public_recording_error()}
        if private:
            out["bag_paths"] = [str(b) for b in teleop.bags]
            out["recording_error"] = teleop.recording_error
        return out


def _page(path: Path):
    def page() -> FileResponse:
        return FileResponse(path, media_type="text/html")

    return page


async def _send_loop(websocket: WebSocket, client: Client) -> None:
    while True:
        await websocket.send_text(await client.queue.get())


def create_app(teleop: Teleop, *, token: str, study_out: Path | None = None,
               hosts: AllowedHosts | None = None) -> FastAPI:
    """The FastAPI app of ``lad serve`` around ``teleop``; control connections need ``token``. With
    ``study_out``, the intention-inference study's pages too (``/study``, :func:`lad.apps.web.study.mount_study`;
    its drives are generated on the first visit), writing their answers there. ``hosts``: the names the server
    answers to (default: the loopback names only).

    The app owns the tick loop (started and stopped with the app's lifespan) and closes ``teleop``'s
    recording when it stops. ``app.state.hub`` is the :class:`Hub`, ``app.state.token`` the token.
    """
    hub = Hub(teleop)

    @contextlib.asynccontextmanager
    async def lifespan(_app: FastAPI):
        hub.task = asyncio.create_task(hub.run())
        try:
            yield
        finally:
            hub.task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await hub.task
            teleop.close()

    app = FastAPI(title="lad serve", lifespan=lifespan, docs_url=None, redoc_url=None, openapi_url=None)
    app.state.hub, app.state.token = hub, token
    app.add_middleware(HostGuard, hosts=hosts or AllowedHosts())
    install_json_errors(app)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    if study_out is not None:
        from lad.apps.web.study import mount_study

        mount_study(app, token=token, out_dir=study_out)
    for route, page in PAGES.items():
        app.add_api_route(route, _page(STATIC / page), methods=["GET"], include_in_schema=False)

    @app.get("/api/status", include_in_schema=False)
    def status(request: Request) -> JSONResponse:
        return JSONResponse(hub.status(private=token_matches(presented_token(request), token)))

    async def serve(websocket: WebSocket, role: str) -> None:
        await websocket.accept()
        if role != "view" and not token_matches(presented_token(websocket), token):
            await websocket.close(code=WS_REFUSED, reason=close_reason(
                "a valid token is required: open the URL lad serve printed (…?token=…)"))
            return
        client = hub.join(role)
        if role != "view":
            teleop.claim(role, client.id)
        sender = asyncio.create_task(_send_loop(websocket, client))
        limiter = RateLimiter()
        loop = asyncio.get_running_loop()
        try:
            await websocket.send_text(teleop.hello(role))
            if role != "driver":
                picture = teleop.map_message(force=True)
                if picture is not None:
                    await websocket.send_text(picture)
            while True:
                received = await websocket.receive()
                if received["type"] == "websocket.disconnect":
                    break
                text = received.get("text")
                if role == "view":
                    continue  # view-only pages act on nothing
                if text is None:
                    client.offer(json.dumps({"type": "error", "message": "binary messages are not understood: "
                                                                          "send JSON text"}))
                    continue
                if not limiter.allow(loop.time()):
                    hub.rate_limited += 1  # a flood is dropped unread
                    continue
                reply = _handle(hub, client, text, loop.time())
                if reply is not None:
                    client.offer(json.dumps(reply))
        except WebSocketDisconnect:
            pass
        finally:
            sender.cancel()
            hub.leave(client)

    @app.websocket("/ws/view")
    async def view(websocket: WebSocket) -> None:
        await serve(websocket, "view")

    @app.websocket("/ws/driver")
    async def driver(websocket: WebSocket) -> None:
        await serve(websocket, "driver")

    @app.websocket("/ws/assistant")
    async def assistant(websocket: WebSocket) -> None:
        await serve(websocket, "assistant")

    return app


def _handle(hub: Hub, client: Client, text: str, now: float) -> dict | None:
    """Act on one message of a control page; returns a reply for that page, if any."""
    teleop = hub.teleop
    try:
        message = parse_message(text)
        kind = message["type"]
        if kind == "input":
            seat_input = teleop.driver_input if client.role == "driver" else teleop.assistant_input
            if seat_input(parse_input(message), now, client.id):
                hub.arm_failsafe(client.role)
            return None
        if kind in ("roles", "new_run"):
            roles = teleop.roles_from(message) if kind == "roles" else None
            if roles == teleop.roles:
                return None  # nothing changes, no new bag
            if not hub.runs.allow(now):
                raise MessageError(f"{kind}: at most {NEW_RUN_RATE:g} new run or change of roles a second "
                                   "(each starts a new bag); try again in a moment")
            if kind == "roles":
                teleop.set_roles(roles)
                hub.broadcast(json.dumps({"type": "roles", "roles": teleop.roles.as_dict(),
                                          "recording": teleop.recording}))
            else:
                teleop.new_run()
            return None
        if kind == "ping":
            return {"type": "pong", "t": message.get("t") if isinstance(message.get("t"), (int, float)) else None}
        raise MessageError(f"unknown message type {kind!r}")
    except (MessageError, LadError) as error:
        return {"type": "error", "message": str(error)}
