"""The live view over the Foxglove WebSocket protocol: a client (subprotocol foxglove.sdk.v1) sees the bags'
topics and types, subscribes, and decodes the LaserScan and the map of a drive."""

from __future__ import annotations

import json
import struct
import time

import numpy as np
import pytest

pytest.importorskip("foxglove")
from websockets.sync.client import connect  # noqa: E402

from lad.agents.help_policy import HelpPolicy  # noqa: E402
from lad.apps.live import SUBPROTOCOL, LiveView  # noqa: E402
from lad.data.messages import TOPICS, typestore  # noqa: E402
from lad.sim.spec_yaml import get_spec  # noqa: E402
from lad.triad.loop import Seat, Triad  # noqa: E402
from lad.world.catalogue import get_course  # noqa: E402

MESSAGE_DATA = 0x01  # the protocol's binary opcode of a message


def _json(ws, op: str, timeout: float = 10.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        frame = ws.recv(timeout=max(0.01, deadline - time.monotonic()))
        if isinstance(frame, str) and json.loads(frame).get("op") == op:
            return json.loads(frame)
    raise AssertionError(f"no {op!r} message within {timeout} s")


def test_a_foxglove_client_decodes_the_scan_and_the_map_of_a_drive():
    course, spec = get_course("test"), get_spec("arta")
    triad = Triad(course, spec, [Seat(driver="driver-3", assistant="simulated", help_policy=HelpPolicy(kind="always"))])
    ticks = []
    view = LiveView(course, spec, port=0)
    try:
        assert view.server is not None and view.port > 0
        with connect(f"ws://127.0.0.1:{view.port}", subprotocols=[SUBPROTOCOL], open_timeout=10) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            _json(ws, "serverInfo")
            channels = {c["topic"]: c for c in _json(ws, "advertise")["channels"]}
            assert {t: c["schemaName"] for t, c in channels.items()} == TOPICS
            assert {c["encoding"] for c in channels.values()} == {"cdr"}
            wanted = {1: "/scan", 2: "/map"}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": k, "channelId": channels[t]["id"]} for k, t in wanted.items()]}))
            time.sleep(0.3)  # the server registers the subscriptions
            lap = triad.start_lap(course.tracks[1], seed=0, sink=lambda tick: (ticks.append(tick), view(tick)))
            for _ in range(3):
                lap.step()
            got: dict[str, list[bytes]] = {}
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline and not all(t in got for t in wanted.values()):
                frame = ws.recv(timeout=max(0.01, deadline - time.monotonic()))
                if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                    subscription, _log_time = struct.unpack_from("<IQ", frame, 1)
                    got.setdefault(wanted[subscription], []).append(frame[13:])
    finally:
        view.close()
    store = typestore()
    scan = store.deserialize_cdr(got["/scan"][0], TOPICS["/scan"])
    first = [t for t in ticks if np.array_equal(np.asarray(scan.ranges), t.values["scan"][0].astype(np.float32),
                                                equal_nan=True)]
    assert len(scan.ranges) == 720 and first, "the scan received is one of the drive's merged scans"
    assert scan.header.frame_id == "base_link"
    grid = store.deserialize_cdr(got["/map"][0], TOPICS["/map"])
    h, w = course.grid.shape
    assert (grid.info.width, grid.info.height) == (w, h)
    np.testing.assert_array_equal(np.asarray(grid.data).reshape(h, w), course.grid.occupancy)


def test_the_live_view_binds_loopback_by_default():
    view = LiveView(get_course("test"), get_spec("arta"), port=0)
    try:
        import socket

        with socket.create_connection(("127.0.0.1", view.port), timeout=5):
            pass
        with pytest.raises(OSError), socket.create_connection((_own_address(), view.port), timeout=2):
            pass
    finally:
        view.close()


def _own_address() -> str:
    """This machine's address on its first non-loopback interface (the route to a public address)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: nothing is sent by a UDP connect
            address = s.getsockname()[0]
        except OSError:
            pytest.skip("no non-loopback interface to check against")
    if address.startswith("127."):
        pytest.skip("no non-loopback interface to check against")
    return address
