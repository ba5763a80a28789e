"""`lad serve` over real WebSockets on loopback: the token, view-only pages, both 300 ms failsafes, and load."""

from __future__ import annotations

import asyncio
import json
import time

import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

TICKS = 40  # bound on the ticks a test waits for anything


def ticks(ws, n=TICKS):
    """The next ``n`` tick messages (other messages are skipped)."""
    for _ in range(10 * n):
        message = json.loads(ws.recv(timeout=5))
        if message["type"] == "tick":
            yield message
            n -= 1
            if n == 0:
                return


def latest_tick(ws):
    """Drain what is queued; the newest tick (waits for one if none is queued)."""
    newest = None
    while True:
        try:
            message = json.loads(ws.recv(timeout=0 if newest else 5))
        except TimeoutError:
            return newest
        if message["type"] == "tick":
            newest = message


def at_rest(ws):
    """Send the stick at rest once, as a page does when it opens (the dead-man switch wants it)."""
    tick = next(ticks(ws, 1))
    ws.send(json.dumps({"type": "input", "tick": tick["tick"], "stick": [0.0, 0.0]}))


def refused(url, **options):
    """The close code and reason of a socket the server accepts and at once closes."""
    with connect(url, open_timeout=5, **options) as ws, pytest.raises(ConnectionClosed) as closed:
        ws.recv(timeout=5)
    return closed.value.rcvd.code, closed.value.rcvd.reason


def set_roles(server, **roles):
    with connect(f"{server.ws}/ws/driver?token={server.token}") as ws:
        ws.send(json.dumps({"type": "roles", **roles}))
        ws.send(json.dumps({"type": "new_run"}))
        for tick in ticks(ws):
            if all(tick["roles"][k] == v for k, v in roles.items()):
                return
    pytest.fail(f"roles {roles} not taken")


def test_the_study_pages_are_served_beside_the_teleoperation_and_need_the_token(server):
    import urllib.error
    import urllib.request

    with urllib.request.urlopen(f"{server.base}/study", timeout=5) as page:
        assert page.status == 200 and "text/html" in page.headers["content-type"]
    with urllib.request.urlopen(f"{server.base}/static/view3d.js", timeout=5) as script:
        assert b"createFirstPersonView" in script.read()
    request = urllib.request.Request(f"{server.base}/study/api/participants", data=b"{}", method="POST",
                                     headers={"content-type": "application/json"})
    with pytest.raises(urllib.error.HTTPError) as refused:
        urllib.request.urlopen(request, timeout=5)
    assert refused.value.code in (401, 403)


def test_without_the_token_nothing_can_control(server):
    for url in (f"{server.ws}/ws/driver", f"{server.ws}/ws/assistant?token=wrong", f"{server.ws}/ws/driver?token="):
        code, reason = refused(url)
        assert code == 4403 and "token" in reason
    code, _ = refused(f"{server.ws}/ws/driver?token={server.token}", origin="http://evil.example")
    assert code == 4403  # the token, but from a page of another site
    set_roles(server, driver="person", assistant="simulated")
    # A view-only page may send what it likes: the wheelchair stays where the stale-driver failsafe holds it.
    with connect(f"{server.ws}/ws/view") as view:
        assert json.loads(view.recv(timeout=5))["type"] == "hello"
        for tick in ticks(view, 20):
            view.send(json.dumps({"type": "input", "tick": tick["tick"], "stick": [1.0, 0.5], "help": True}))
            view.send(json.dumps({"type": "roles", "driver": "optimal"}))
        assert tick["failsafe"]["driver_stale"] and tick["command"] == [0.0, 0.0]
    assert server.status()["roles"]["driver"] == "person"


def test_a_driver_input_older_than_300_ms_stops_the_wheelchair(server):
    set_roles(server, driver="person", assistant="simulated")
    with connect(f"{server.ws}/ws/driver?token={server.token}") as ws:
        at_rest(ws)
        for tick in ticks(ws, 15):
            ws.send(json.dumps({"type": "input", "tick": tick["tick"], "stick": [1.0, 0.4], "help": False}))
        assert not tick["failsafe"]["driver_stale"] and tick["intended"] == [1.0, 0.4]
        assert tick["command"] != [0.0, 0.0]
        # Quiet: no input at all.
        for tick in ticks(ws):
            if tick["failsafe"]["driver_stale"]:
                break
        assert tick["failsafe"]["driver_stale"] and tick["command"] == [0.0, 0.0]
        # Lagging: inputs keep coming, but name a tick seen long ago.
        at_rest(ws)
        for tick in ticks(ws, 10):
            ws.send(json.dumps({"type": "input", "tick": tick["tick"], "stick": [1.0, 0.4]}))
        assert not tick["failsafe"]["driver_stale"]
        old = tick["tick"]
        for tick in ticks(ws):
            ws.send(json.dumps({"type": "input", "tick": old, "stick": [1.0, 0.4]}))
            if tick["failsafe"]["driver_stale"]:
                break
        assert tick["failsafe"]["driver_stale"] and tick["command"] == [0.0, 0.0]


def test_an_assistant_link_lost_for_300_ms_stops_assistance_and_the_driver_keeps_control(server):
    set_roles(server, driver="person", assistant="person")
    with connect(f"{server.ws}/ws/driver?token={server.token}") as driver, \
            connect(f"{server.ws}/ws/assistant?token={server.token}") as assistant:
        at_rest(driver)
        at_rest(assistant)
        def drive(assist: bool, listening: bool = True):
            tick = latest_tick(driver)
            driver.send(json.dumps({"type": "input", "tick": tick["tick"], "stick": [0.5, 0.0], "help": True}))
            seen = latest_tick(assistant) if listening else None
            if assist and seen is not None:
                assistant.send(json.dumps({"type": "input", "tick": seen["tick"], "stick": [0.2, 0.7]}))
            return tick

        for _ in range(15):
            tick = drive(assist=True)
        assert tick["steering"] == 1 and tick["assistant"] == 0.7 and tick["arbitrated"][1] == 0.7
        for _ in range(TICKS):
            tick = drive(assist=False)  # the assistant's page still listens but says nothing
            if tick["failsafe"]["assistant_stale"]:
                break
        for _ in range(3):
            tick = drive(assist=False)
        assert tick["failsafe"]["assistant_stale"] and not tick["failsafe"]["driver_stale"]
        assert tick["steering"] == 0 and tick["arbitrated"] == [0.5, 0.0]  # the driver's own stick
        assistant.close()  # dropped outright: the same
        for _ in range(5):
            tick = drive(assist=False, listening=False)
        assert tick["steering"] == 0 and tick["arbitrated"] == [0.5, 0.0]


def test_a_flood_of_messages_is_rate_limited_and_bad_ones_change_nothing(server):
    set_roles(server, driver="person", assistant="simulated")
    before = server.status()["rate_limited"]
    with connect(f"{server.ws}/ws/driver?token={server.token}") as ws:
        tick = next(ticks(ws, 1))
        for _ in range(300):  # far beyond 40 messages a second
            ws.send(json.dumps({"type": "input", "tick": tick["tick"], "stick": [0.0, 0.0]}))
        ws.send('{"type": "roles", "driver": "optimal", "stick": [NaN, 0]}')  # may be dropped or refused
        ws.send(b"\x00binary")
        tick = list(ticks(ws, 15))[-1]  # still ticking
    status = server.status()
    assert status["rate_limited"] > before + 200 and status["errors"] == 0
    assert status["roles"]["driver"] == "person" and tick["roles"]["driver"] == "person"


def test_twenty_viewers_at_10_hz_keep_the_tick_rate(server):
    """20 view-only pages on loopback for 4 s (bounded): the server keeps >= 9.5 ticks per second."""
    import websockets

    seconds, viewers = 4.0, 20

    async def viewer(counts, k):
        async with websockets.connect(f"{server.ws}/ws/view", max_size=2**22) as ws:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                try:
                    message = await asyncio.wait_for(ws.recv(), timeout=1.0)
                except TimeoutError:
                    continue
                if '"type": "tick"' in message[:20]:
                    counts[k] += 1

    async def crowd():
        counts = [0] * viewers
        before, t0 = server.status()["tick"], time.monotonic()
        await asyncio.gather(*(viewer(counts, k) for k in range(viewers)))
        after, t1 = server.status()["tick"], time.monotonic()
        return counts, (after - before) / (t1 - t0)

    counts, rate = asyncio.run(asyncio.wait_for(crowd(), timeout=30))
    assert rate >= 9.5, f"{rate:.2f} ticks/s with {viewers} viewers"
    assert min(counts) >= 0.9 * 10 * seconds * 0.9, counts  # every viewer got (nearly) every tick
    assert server.status()["errors"] == 0


def test_the_failsafe_stops_the_wheelchair_within_300_ms_of_the_last_input(server):
    """Ten trials: drive, then go quiet; the tick that stops the wheelchair (failsafe set, command zero) must
    arrive within 300 ms of the last input sent, plus a scheduling tolerance.

    The tolerance, 60 ms, is for what lies outside the server's contract: waking this test's thread and the
    server's event loop on a shared two-core machine, one tick's computation (about 1 ms) and loopback; with
    about seven busy processes per core it measured 0-46 ms. The server's timer fires 300 ms after the send
    time of the tick the input had seen, which is before the input itself was sent; a server that checks the
    age only at its 10 Hz ticks stops 300-400 ms after, plus the same overhead.
    """
    tolerance = 0.06  # [s]
    set_roles(server, driver="person", assistant="simulated")
    delays = []
    with connect(f"{server.ws}/ws/driver?token={server.token}") as ws:
        for _ in range(10):
            at_rest(ws)
            for tick in ticks(ws, 5):
                ws.send(json.dumps({"type": "input", "tick": tick["tick"], "stick": [0.6, 0.0]}))
                last = time.monotonic()
            for tick in ticks(ws, 10):
                if tick["failsafe"]["driver_stale"]:
                    delays.append(time.monotonic() - last)
                    break
            assert tick["failsafe"]["driver_stale"] and tick["command"] == [0.0, 0.0]
    print("failsafe stops after the last input [s]:", [round(d, 3) for d in delays])
    assert max(delays) <= 0.3 + tolerance, [round(d, 3) for d in delays]
