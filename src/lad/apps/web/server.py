"""``lad serve``'s web server: FastAPI pages and WebSockets around a :class:`~lad.apps.web.runtime.Teleop`.

The simulation runs in the server, 10 ticks a second on real time (:class:`~lad.apps.web.pacing.TickClock`);
pages connect over WebSocket and get each tick as JSON:

- ``/ws/driver?token=…`` and ``/ws/assistant?token=…``: the control connections (the token is required,
  :func:`~lad.apps.web.security.require_token`); they send ``input`` (stick and buttons), ``roles`` and
  ``new_run`` messages;
- ``/ws/view``: view-only (no token); whatever it sends is read and dropped.

A browser's connection from a page of another site (its ``Origin``) is refused outright.

Every page is a static file of the package (``static/``): nothing is fetched from the internet. A slow page
never holds up the ticks: each connection has a short queue and loses its oldest messages first.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import logging
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from fastapi import Depends, FastAPI, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from lad.apps.web.pacing import TickClock
from lad.apps.web.runtime import MAP_EVERY, Teleop
from lad.apps.web.security import (
    MessageError,
    RateLimiter,
    origin_allowed,
    parse_input,
    parse_message,
    require_token,
)
from lad.core.errors import LadError

STATIC = Path(__file__).parent / "static"
PAGES = {"/": "index.html", "/driver": "driver.html", "/assistant": "assistant.html",
         "/view": "assistant.html"}  # the view page is the assistant's without controls (assistant.js)
QUEUE = 8  # messages waiting for a page before its oldest are dropped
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
        """Tick at the session's rate until cancelled."""
        loop = asyncio.get_running_loop()
        teleop = self.teleop
        clock = TickClock(teleop.session.dt, start=loop.time())
        while True:
            await asyncio.sleep(clock.delay(loop.time()))
            try:
                tick = teleop.tick(loop.time())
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

    def status(self) -> dict:
        teleop = self.teleop
        roles = [c.role for c in self.clients.values()]
        return {"tick": -1 if teleop.last is None else teleop.last.index, "rate": round(teleop.tick_rate(), 3),
                "roles": teleop.roles.as_dict(), "viewers": roles.count("view"), "drivers": roles.count("driver"),
                "assistants": roles.count("assistant"), "recording": teleop.recording,
                "bags": [str(b) for b in teleop.bags], "errors": self.errors, "rate_limited": self.rate_limited,
                "failsafe": teleop.failsafe}


def _page(path: Path):
    def page() -> FileResponse:
        return FileResponse(path, media_type="text/html")

    return page


async def _send_loop(websocket: WebSocket, client: Client) -> None:
    while True:
        await websocket.send_text(await client.queue.get())


def create_app(teleop: Teleop, *, token: str, study_out: Path | None = None) -> FastAPI:
    """The FastAPI app of ``lad serve`` around ``teleop``; control connections need ``token``. With
    ``study_out``, the intention-inference study's pages too (``/study``, :func:`lad.apps.web.study.mount_study`;
    its drives are generated on the first visit), writing their answers there.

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
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    if study_out is not None:
        from lad.apps.web.study import mount_study

        mount_study(app, token=token, out_dir=study_out)
    for route, page in PAGES.items():
        app.add_api_route(route, _page(STATIC / page), methods=["GET"], include_in_schema=False)

    @app.get("/api/status", include_in_schema=False)
    def status() -> JSONResponse:
        return JSONResponse(hub.status())

    async def serve(websocket: WebSocket, role: str) -> None:
        if not origin_allowed(websocket.headers.get("origin"), websocket.headers.get("host")):
            await websocket.close(code=1008, reason="pages of another site may not connect")
            return
        await websocket.accept()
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
                if text is None or role == "view":
                    continue  # view-only pages act on nothing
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

    @app.websocket("/ws/driver", dependencies=[Depends(require_token(token))])
    async def driver(websocket: WebSocket) -> None:
        await serve(websocket, "driver")

    @app.websocket("/ws/assistant", dependencies=[Depends(require_token(token))])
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
            seat_input(parse_input(message), now, client.id)
            return None
        if kind == "roles":
            teleop.set_roles(teleop.roles_from(message))
            hub.broadcast(json.dumps({"type": "roles", "roles": teleop.roles.as_dict(),
                                      "recording": teleop.recording}))
            return None
        if kind == "new_run":
            teleop.new_run()
            return None
        if kind == "ping":
            return {"type": "pong", "t": message.get("t") if isinstance(message.get("t"), (int, float)) else None}
        raise MessageError(f"unknown message type {kind!r}")
    except (MessageError, LadError) as error:
        return {"type": "error", "message": str(error)}
