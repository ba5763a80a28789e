"""Hostile clients against every HTTP route and WebSocket of `lad serve` (the study's included): generated
bodies and frames with and without the token, wrong Host and Origin headers, oversized messages in bytes. The
server must answer a 4xx or close the socket with a code, never a 500; an exception inside the app would
propagate out of the test client and fail the test (a traceback in the server's log is the same bug).

In-process (FastAPI's test client, Host 127.0.0.1:8000) so that hypothesis can try many inputs quickly; the
real sockets are checked in the last tests, against the `lad serve` of conftest.py.
"""

from __future__ import annotations

import json
import urllib.error
import urllib.request

import pytest

pytest.importorskip("fastapi")
from fastapi.testclient import TestClient  # noqa: E402
from hypothesis import HealthCheck, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from starlette.routing import Mount, Route, WebSocketRoute  # noqa: E402

from lad.apps.web.runtime import Roles, Teleop  # noqa: E402
from lad.apps.web.security import MessageError, parse_json  # noqa: E402
from lad.apps.web.server import create_app  # noqa: E402
from lad.apps.web.study import StudyServer, mount_study  # noqa: E402
from lad.evaluate.study.protocol import ProtocolConfig  # noqa: E402
from lad.evaluate.study.stimuli import StimulusSpec, generate_drives  # noqa: E402
from lad.world.catalogue import get_course  # noqa: E402

TOKEN = "hostile-test-token"
BASE = "http://127.0.0.1:8000"
SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

# Every route of the app, with a concrete path (`{sid}` is filled in with a real participant).
HTTP_ROUTES = [("GET", "/"), ("GET", "/driver"), ("GET", "/assistant"), ("GET", "/view"), ("GET", "/api/status"),
               ("GET", "/static/common.js"), ("GET", "/study"), ("GET", "/study/static/study.js"),
               ("GET", "/study/api/map"), ("POST", "/study/api/participants"),
               ("GET", "/study/api/participants/{sid}"), ("GET", "/study/api/participants/{sid}/trials/0"),
               ("POST", "/study/api/participants/{sid}/trials/0/answer"),
               ("GET", "/study/api/summary")]
PUBLIC = {"/", "/driver", "/assistant", "/view", "/api/status", "/static/common.js", "/study",
          "/study/static/study.js"}
SOCKETS = ["/ws/view", "/ws/driver", "/ws/assistant", "/study/api/participants/{sid}/trials/0/play"]

json_values = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
                           lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                                       max_size=4), max_leaves=12)
messages = st.fixed_dictionaries({"type": st.sampled_from(["input", "roles", "new_run", "ping", "takeover", "x"])},
                                 optional={"tick": json_values, "stick": json_values, "help": json_values,
                                           "driver": json_values, "assistant": json_values, "goal": json_values,
                                           "t": json_values})
bodies = (st.binary(max_size=64) | json_values.map(lambda v: json.dumps(v).encode())
          | messages.map(lambda v: json.dumps(v).encode())
          | st.sampled_from([b'{"goal": 1e400}', b'{"goal": NaN}', b'{"goal": Infinity}', b'{"goal": -1e999}',
                             b'{"goal": 9.0}', b'{"goal": true}', b'[' * 5000, "€".encode() * 1400]))
frames = bodies | st.text(max_size=64) | messages.map(json.dumps)
hosts = st.sampled_from(["127.0.0.1:8000", "localhost:8000", "[::1]:8000", "127.0.0.2:8000", "evil.example",
                         "evil.example:8000", "127.0.0.1.evil.example", "", "a b", "ÿ"])
origins = st.sampled_from([None, "http://127.0.0.1:8000", "http://localhost:8000", "http://evil.example",
                           "http://evil.example:8000", "http://127.0.0.1:9999", "null", "file://", "ws://x"])


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    teleop = Teleop.build(course="test", track=1, roles=Roles(driver="person", assistant="person"))
    app = create_app(teleop, token=TOKEN)
    drives = generate_drives(StimulusSpec(course="test", start=3, goals=(9, 10), repetitions=1, seed=0),
                             tmp_path_factory.mktemp("stimuli"))
    out = tmp_path_factory.mktemp("answers")
    study = StudyServer(get_course("test"), drives, goals=(9, 10), out_dir=out, seed=0,
                        protocol=ProtocolConfig(trials_per_combination=2, analysed_goals=1))
    mount_study(app, token=TOKEN, out_dir=out, server=study)
    return app


@pytest.fixture(scope="module")
def client(app):
    with TestClient(app, base_url=BASE) as client:  # raises what the app raises: a 500 fails the test
        yield client
    assert app.state.hub.errors == 0


@pytest.fixture(scope="module")
def sid(client):
    return client.post("/study/api/participants", headers={"X-Lad-Token": TOKEN}).json()["id"]


def routes_of(routes):
    """Every (method or "WS", path) of an app's routes, through included routers; static mounts left out."""
    found = set()
    for route in routes:
        if isinstance(route, Mount):
            assert route.path in ("/static", "/study/static"), route.path
        elif isinstance(route, WebSocketRoute):
            found.add(("WS", route.path))
        elif isinstance(route, Route):
            found |= {(m, route.path) for m in route.methods - {"HEAD"}}
        else:  # an included router
            found |= routes_of(getattr(route, "routes", None) or route.original_router.routes)
    return found


def test_the_suite_covers_every_route(app):
    found = routes_of(app.routes)
    covered = {(m, p.replace("{sid}", "{sid}").replace("/0", "/{k}")) for m, p in HTTP_ROUTES}
    covered |= {("WS", p.replace("/0/", "/{k}/")) for p in SOCKETS}
    covered = {(m, p) for m, p in covered if "/static/" not in p}
    assert found == covered


@SETTINGS
@given(route=st.sampled_from(HTTP_ROUTES), body=bodies, with_token=st.booleans(), host=hosts, origin=origins)
def test_http_routes_answer_hostile_requests_with_a_4xx(client, sid, route, body, with_token, host, origin):
    method, path = route
    headers = {"host": host, "content-type": "application/json"}
    if origin is not None:
        headers["origin"] = origin
    if with_token:
        headers["x-lad-token"] = TOKEN
    headers = {k: v.encode("latin-1") for k, v in headers.items()}  # a raw header, not httpx's ASCII check
    reply = client.request(method, path.replace("{sid}", sid), content=body, headers=headers)
    assert reply.status_code < 500, reply.text
    host_ok = host.split(":")[0] in ("127.0.0.1", "localhost", "127.0.0.2") or host.startswith("[::1]")
    origin_ok = origin in (None, "http://127.0.0.1:8000", "http://localhost:8000")
    if not host_ok:
        assert reply.status_code == 421
    elif not origin_ok:
        assert reply.status_code == 403
    elif path not in PUBLIC and not with_token:
        assert reply.status_code == 403
    if reply.headers.get("content-type", "").startswith("application/json") and not (with_token and host_ok
                                                                                        and origin_ok):
        assert "/tmp" not in reply.text and "bag_paths" not in reply.text  # no path without the token


def test_status_reveals_the_bags_paths_only_with_the_token(client):
    assert "bag_paths" not in client.get("/api/status").json()
    assert "bag_paths" in client.get("/api/status", headers={"x-lad-token": TOKEN}).json()


def ws_connect(client, url: str, headers: dict | None = None):
    """The test client's WebSocket with the Host a browser would send (the test client sends `testserver`)."""
    return client.websocket_connect(url, headers=headers or {"host": "127.0.0.1:8000"})


def receive_until_closed_or(ws, wanted, limit=60):
    """Messages until one of type ``wanted`` (returned) or a close (its code returned as an int)."""
    for _ in range(limit):
        message = ws.receive()
        if message["type"] == "websocket.close":
            return message["code"]
        text = message.get("text")
        if text is not None and json.loads(text).get("type") == wanted:
            return json.loads(text)
    pytest.fail(f"neither {wanted!r} nor a close in {limit} messages")


@SETTINGS
@given(path=st.sampled_from(SOCKETS[:3]), frame=frames, with_token=st.booleans(), host=hosts, origin=origins)
def test_the_teleoperation_sockets_survive_hostile_frames(client, path, frame, with_token, host, origin):
    headers = {k: v.encode("latin-1") for k, v in ({"host": host} | ({"origin": origin} if origin else {})).items()}
    url = path + (f"?token={TOKEN}" if with_token else "")
    allowed = (host.split(":")[0] in ("127.0.0.1", "localhost", "127.0.0.2") or host.startswith("[::1]")) and \
        origin in (None, "http://127.0.0.1:8000", "http://localhost:8000") and (with_token or path == "/ws/view")
    with ws_connect(client, url, headers) as ws:
        if not allowed:
            message = ws.receive()
            assert message["type"] == "websocket.close" and message["code"] == 4403, message
            return
        assert json.loads(ws.receive_text())["type"] == "hello"
        if isinstance(frame, bytes):
            ws.send_bytes(frame)
        else:
            ws.send_text(frame)
        if path == "/ws/view":
            return  # a viewer's frames are read and dropped
        ws.send_text(json.dumps({"type": "ping", "t": 1}))
        reply = receive_until_closed_or(ws, "pong")
        assert isinstance(reply, dict), f"closed with {reply}"  # the page's link survives its bad message


@SETTINGS
@given(frame=frames, with_token=st.booleans())
@example(frame='{"type": "input", "assistant": [Infinity]}', with_token=True)  # JSON to Python, not to the server
def test_the_study_play_socket_closes_with_a_code_on_hostile_frames(client, frame, with_token):
    sid = client.post("/study/api/participants", headers={"X-Lad-Token": TOKEN}).json()["id"]  # trials unplayed
    url = f"/study/api/participants/{sid}/trials/0/play?speed=8" + (f"&token={TOKEN}" if with_token else "")
    with ws_connect(client, url) as ws:
        first = ws.receive()
        if not with_token:
            assert first["type"] == "websocket.close" and first["code"] == 4403
            return
        assert first.get("text", "").startswith("{\"type\":\"frame\""), first
        if isinstance(frame, bytes):
            ws.send_bytes(frame)
        else:
            ws.send_text(frame)
        closing = 1003 if isinstance(frame, bytes) else 1009 if len(frame.encode()) > 4096 else None
        if closing is not None:  # frames already in flight may come before the close
            assert receive_until_closed_or(ws, wanted=None) == closing
            return
        reply = receive_until_closed_or(ws, "frame")
        try:  # JSON as the server reads it: strict, no NaN or Infinity
            document = parse_json(frame)
            takeover = isinstance(document, dict) and document.get("type") == "takeover"
        except MessageError:
            takeover = None
        if takeover is None:
            assert reply in (1007, 1009) or isinstance(reply, dict)  # 1007; a frame already in flight
        elif not takeover:
            assert isinstance(reply, dict)  # anything else is ignored and the drive plays on


@pytest.mark.parametrize("url", ["/study/api/participants/nobody/trials/0/play",
                                 "/study/api/participants/{sid}/trials/x/play",
                                 "/study/api/participants/{sid}/trials/99999999999/play"])
def test_the_play_socket_says_not_found_with_4404(client, sid, url):
    with ws_connect(client, url.replace("{sid}", sid) + f"?token={TOKEN}") as ws:
        message = ws.receive()
    assert message["type"] == "websocket.close" and message["code"] == 4404


def test_an_answer_of_infinity_is_a_422_not_a_500(client, sid):
    with ws_connect(client, f"/study/api/participants/{sid}/trials/1/play?speed=8&token={TOKEN}") as ws:
        ws.receive_json()
        ws.send_json({"type": "takeover"})
        while ws.receive_json()["type"] != "takeover":
            pass
    url = f"/study/api/participants/{sid}/trials/1/answer"
    for body in (b'{"goal": 1e400}', b'{"goal": Infinity}', b'{"goal": NaN}', b'{"goal": -1e400}'):
        reply = client.post(url, content=body, headers={"x-lad-token": TOKEN})
        assert reply.status_code == 422 and "finite" in reply.text or "not a number" in reply.text, reply.text
    big = client.post(url, content=b'{"goal": 9, "pad": "' + b"x" * 5000 + b'"}', headers={"x-lad-token": TOKEN})
    assert big.status_code == 413
    assert client.post(url, json={"goal": 9}, headers={"x-lad-token": TOKEN}).status_code == 200


def test_a_4_kib_limit_counts_bytes(client):
    with ws_connect(client, f"/ws/driver?token={TOKEN}") as ws:
        ws.receive_text()
        ws.send_text(json.dumps({"type": "ping", "pad": "€" * 1400}))  # 1,400 characters, 4,200 bytes
        reply = receive_until_closed_or(ws, "error")
    assert "bytes" in reply["message"] and "4096" in reply["message"]


# -- over real sockets, against the lad serve of conftest.py ----------------------------------------------------
def test_a_wrong_host_is_refused_over_http(server):
    port = server.base.rsplit(":", 1)[1]
    request = urllib.request.Request(f"{server.base}/api/status", headers={"Host": f"evil.example:{port}"})
    with pytest.raises(urllib.error.HTTPError) as refused:
        urllib.request.urlopen(request, timeout=5)
    assert refused.value.code == 421
    public = server.status()
    assert isinstance(public["bags"], int) and "bag_paths" not in public
    assert str(server.record) not in json.dumps(public) and str(server.record) not in public["recording"]


def test_dns_rebinding_cannot_watch(server):
    """Host and Origin both the attacker's name (what a rebinding page sends): refused, with a close code."""
    import socket

    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    port = int(server.base.rsplit(":", 1)[1])
    sock = socket.create_connection(("127.0.0.1", port), timeout=5)  # reached by address, named as the attacker's
    with connect(f"ws://evil.example:{port}/ws/view", sock=sock, origin=f"http://evil.example:{port}",
                 open_timeout=5) as ws, pytest.raises(ConnectionClosed) as closed:
        ws.recv(timeout=5)
    assert closed.value.rcvd.code == 4403


def test_a_frame_beyond_the_servers_limit_closes_with_1009(server):
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    with connect(f"{server.ws}/ws/driver?token={server.token}", open_timeout=5, max_size=2**22) as ws, \
            pytest.raises(ConnectionClosed) as closed:
        ws.send("€" * 30_000)  # 30,000 characters, 90,000 bytes: beyond the 64 KiB frame limit
        for _ in range(200):
            ws.recv(timeout=5)
    assert closed.value.rcvd.code == 1009
