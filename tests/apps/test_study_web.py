"""The study's web routes on a bare FastAPI app: tokens, participants, trials that hide the goal, answers scored and
written; and one trial completed in Debian's chromium, with the first-person 3-D view rendering a scan."""

from __future__ import annotations

import csv
import socket
import threading
import time
from pathlib import Path

import pytest

fastapi = pytest.importorskip("fastapi")
from fastapi import FastAPI  # noqa: E402
from fastapi.testclient import TestClient  # noqa: E402
from tests.chromium import CHROMIUM, Chromium  # noqa: E402

from lad.apps.web.study import StudyServer, mount_study, scan_map  # noqa: E402
from lad.evaluate.study.protocol import COMBINATIONS, ProtocolConfig  # noqa: E402
from lad.evaluate.study.stimuli import StimulusSpec, generate_drives  # noqa: E402
from lad.world.catalogue import get_course  # noqa: E402

TOKEN = "s3cret-token"


@pytest.fixture(scope="module")
def drives(tmp_path_factory):
    spec = StimulusSpec(course="test", start=3, goals=(9, 10), repetitions=1, seed=0)
    return generate_drives(spec, tmp_path_factory.mktemp("stimuli"))


def make_app(drives, out: Path) -> tuple[FastAPI, StudyServer]:
    server = StudyServer(get_course("test"), drives, goals=(9, 10), out_dir=out, seed=0,
                         protocol=ProtocolConfig(trials_per_combination=2, analysed_goals=1))
    app = FastAPI()
    mount_study(app, token=TOKEN, out_dir=out, server=server)
    return app, server


def test_web_package_docstring_is_the_agreed_line():
    text = (Path(__file__).parents[2] / "src/lad/apps/web/__init__.py").read_text()
    assert text == '"""The web teleoperation app: lad serve (server, pages) and the intention-inference study."""\n'


def test_page_and_static_files_are_served(drives, tmp_path):
    client = TestClient(make_app(drives, tmp_path)[0])
    assert "Take over" in client.get("/study").text
    for name in ("study.js", "study.css", "view3d.js"):
        assert client.get(f"/study/static/{name}").status_code == 200
    assert "createFirstPersonView" in client.get("/study/static/view3d.js").text


def play(client, sid: str, k: int, *, frames_before: int = 3, speed: float = 8.0) -> tuple[list[dict], dict]:
    """Play trial k over the socket, take over after ``frames_before`` frames; the frames and the reply."""
    frames = []
    with client.websocket_connect(f"/study/api/participants/{sid}/trials/{k}/play?token={TOKEN}&speed={speed}") as ws:
        while len(frames) < frames_before:
            frames.append(ws.receive_json())
        ws.send_json({"type": "takeover"})
        while True:
            message = ws.receive_json()
            if message["type"] == "takeover":
                return frames, message
            frames.append(message)  # frames already in flight when the take-over was sent


def test_no_token_no_participant_no_playback_and_no_answer(drives, tmp_path):
    from starlette.websockets import WebSocketDisconnect

    app, server = make_app(drives, tmp_path)
    client = TestClient(app)
    assert client.post("/study/api/participants").status_code == 403
    assert client.post("/study/api/participants", headers={"X-Lad-Token": "wrong"}).status_code == 403
    sid = client.post("/study/api/participants", params={"token": TOKEN}).json()["id"]
    with pytest.raises(WebSocketDisconnect) as closed:
        with client.websocket_connect(f"/study/api/participants/{sid}/trials/0/play?token=wrong") as ws:
            ws.receive_json()
    assert closed.value.code == 4403
    play(client, sid, 0)
    reply = client.post(f"/study/api/participants/{sid}/trials/0/answer", json={"goal": 9})
    assert reply.status_code == 403
    assert not list(tmp_path.glob("participant-*.csv"))


def test_a_participant_is_scored_and_written(drives, tmp_path):
    from starlette.websockets import WebSocketDisconnect

    app, server = make_app(drives, tmp_path)
    client = TestClient(app)
    headers = {"X-Lad-Token": TOKEN}
    participant = client.post("/study/api/participants", headers=headers).json()
    assert participant["trials"] == 8 and sorted(participant["combinations"]) == sorted(COMBINATIONS)
    sid = participant["id"]
    assert client.post(f"/study/api/participants/{sid}/trials/0/answer", headers=headers,
                       json={"goal": 9}).status_code == 409  # not played yet
    shown, times = {}, {}
    for k in range(participant["trials"]):
        trial = client.get(f"/study/api/participants/{sid}/trials/{k}", headers=headers).json()
        assert "goal" not in trial and "frames" not in trial and [g["id"] for g in trial["goals"]] == [9, 10]
        frames, reply = play(client, sid, k, frames_before=2 + k)
        stand = client.get(f"/study/api/participants/{sid}", headers=headers).json()
        assert stand["next"] == k and stand["takeovers"] == {str(k): reply["time"]}  # what a reloaded page resumes
        assert [f["i"] for f in frames] == list(range(len(frames)))
        assert reply["time"] == frames[-1]["t"] and not reply["ended"]  # the last frame shown is the take-over
        for f in frames:
            assert ("stick" in f) == ("haptic" in trial["cues"]) and ("gaze" in f) == ("gaze" in trial["cues"])
            assert len(f["pose"]) == 3 and len(f["scan"]) == 180
        shown[trial["combination"]] = trial["cues"]
        times[k] = reply["time"]
        truth = server.participants[sid].trials[k].goal
        picked = truth if k % 2 == 0 else 19 - truth  # right on even trials, wrong (the other goal) on odd ones
        answer = client.post(f"/study/api/participants/{sid}/trials/{k}/answer", headers=headers, json={"goal": picked})
        assert answer.status_code == 200, answer.text
        assert answer.json()["next"] == (k + 1 if k + 1 < participant["trials"] else None)
    assert shown == {name: sorted(cues) for name, cues in COMBINATIONS.items()}
    stand = client.get(f"/study/api/participants/{sid}", headers=headers).json()
    assert stand == {"id": sid, "trials": 8, "next": None, "takeovers": {}}
    again = client.post(f"/study/api/participants/{sid}/trials/0/answer", headers=headers, json={"goal": 9})
    assert again.status_code == 409  # answered once only
    with pytest.raises(WebSocketDisconnect) as closed:  # and played once only
        with client.websocket_connect(f"/study/api/participants/{sid}/trials/0/play?token={TOKEN}") as ws:
            ws.receive_json()
    assert closed.value.code == 4409
    rows = list(csv.DictReader((tmp_path / f"participant-{sid}.csv").open()))
    assert len(rows) == 8
    for row in rows:
        drive = server.drives[row["drive"]]
        correct = row["picked"] == row["goal"]
        assert int(row["accuracy"]) == correct and int(row["trial"]) % 2 == (0 if correct else 1)
        assert float(row["takeover_time"]) == pytest.approx(times[int(row["trial"])])
        assert float(row["iihs"]) == pytest.approx(correct * (1 - times[int(row["trial"])] / drive.duration), abs=1e-5)
    summary = list(csv.DictReader((tmp_path / "summary.csv").open()))
    assert [r["combination"] for r in summary] == list(COMBINATIONS) and all(int(r["n"]) == 1 for r in summary)
    text = (tmp_path / "summary.md").read_text()
    assert "IIHS" in text and f"| {sid} |" in text
    assert client.get("/study/api/summary", headers=headers).json()["combinations"][0]["n"] == 1


def test_bad_answers_are_refused(drives, tmp_path):
    client = TestClient(make_app(drives, tmp_path)[0])
    headers = {"X-Lad-Token": TOKEN}
    sid = client.post("/study/api/participants", headers=headers).json()["id"]
    play(client, sid, 0)
    url = f"/study/api/participants/{sid}/trials/0/answer"
    assert client.post(url, headers=headers, json={"goal": 4}).status_code == 422  # not one of the goals
    assert client.post(url, headers=headers, json={"goal": "nine"}).status_code == 422
    assert client.post(url, headers=headers, content=b'{"goal": NaN}').status_code == 422
    assert client.post(url, headers=headers, json={}).status_code == 422
    assert client.get(f"/study/api/participants/{sid}/trials/99", headers=headers).status_code == 404
    assert client.get("/study/api/participants/nobody/trials/0", headers=headers).status_code == 404
    assert client.post(url, headers=headers, json={"goal": 9}).status_code == 200


def test_a_drive_played_to_its_end_is_taken_over_at_its_duration(drives, tmp_path):
    app, server = make_app(drives, tmp_path)
    client = TestClient(app)
    sid = client.post("/study/api/participants", headers={"X-Lad-Token": TOKEN}).json()["id"]
    drive = server.drives[server.participants[sid].trials[0].drive]
    with client.websocket_connect(f"/study/api/participants/{sid}/trials/0/play?token={TOKEN}&speed=1000") as ws:
        messages = [ws.receive_json() for _ in range(drive.n_ticks + 1)]
    assert [m["type"] for m in messages] == ["frame"] * drive.n_ticks + ["takeover"]
    assert messages[-1]["ended"] and messages[-1]["time"] == pytest.approx(drive.duration)


def test_the_map_is_built_from_the_scans(drives):
    course = get_course("test")
    m = scan_map(drives, course)
    assert m["width"] == 200 and m["height"] == 200 and m["cells"]
    occupied = course.grid.occupancy  # every mapped cell lies near a wall of the course
    cells = [(c // m["width"], c % m["width"]) for c in m["cells"]]
    near = sum(occupied[max(0, 2 * r - 2):2 * r + 4, max(0, 2 * c - 2):2 * c + 4].max() > 50 for r, c in cells)
    assert near / len(cells) > 0.95


# -- in the browser --------------------------------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def live_server(drives, tmp_path):
    uvicorn = pytest.importorskip("uvicorn")
    app, server = make_app(drives, tmp_path)
    port = _free_port()
    config = uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning")
    web = uvicorn.Server(config)
    thread = threading.Thread(target=web.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not web.started and time.monotonic() < deadline:
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}", server, tmp_path
    web.should_exit = True
    thread.join(timeout=10)


@pytest.fixture
def chromium():
    if not Path(CHROMIUM).exists():
        pytest.skip(f"Debian's chromium is missing ({CHROMIUM}; apt-get install -y chromium)")
    with Chromium() as browser:
        yield browser


VIEW3D_PROBE = """async ({ranges}) => {
    const { createFirstPersonView } = await import('/study/static/view3d.js');
    const canvas = document.createElement('canvas');
    canvas.style.width = '160px'; canvas.style.height = '100px';
    document.body.appendChild(canvas);
    const view = createFirstPersonView(canvas);
    const quads = view.update({ranges, angle_min: 0, angle_increment: 2 * Math.PI / ranges.length,
                               range_max: 10, pose: [5, 5, 0.3]});
    const c = document.createElement('canvas'); c.width = canvas.width; c.height = canvas.height;
    const ctx = c.getContext('2d'); ctx.drawImage(canvas, 0, 0);
    const at = (fx, fy) => Array.from(ctx.getImageData(Math.floor(fx * c.width), Math.floor(fy * c.height), 1, 1).data);
    return {quads, centre: at(0.5, 0.45), top: at(0.05, 0.05), bottom: at(0.5, 0.95)};
}"""


def test_first_person_view_extrudes_the_scan_into_walls(live_server, chromium):
    """A wall 2 m ahead covers the middle of the view in the wall's colour; without returns the middle shows the
    sky or floor; the floor is below either way."""
    url, _, _ = live_server
    page = chromium.new_page()
    page.goto(f"{url}/study?token={TOKEN}")
    wall = [2.0 if (i < 40 or i > 680) else float("inf") for i in range(720)]  # ±20° ahead
    empty = [float("inf")] * 720
    with_wall = page.evaluate(VIEW3D_PROBE, {"ranges": wall})
    without = page.evaluate(VIEW3D_PROBE, {"ranges": empty})
    assert with_wall["quads"] == 78 and without["quads"] == 0  # 79 contiguous beams across channel 0
    r, g, b, _ = with_wall["centre"]
    assert r > g + 40 and r > b + 40  # the wall's brick red
    r, g, b, _ = without["centre"]
    assert not (r > g + 40 and r > b + 40)
    for probe in (with_wall, without):
        assert probe["top"][2] > probe["top"][0] + 40  # sky: blue above, beside the wall
        fr, fg, fb, _ = probe["bottom"]
        assert abs(fr - fg) < 40 and fr > 100  # floor: a grey-beige checker below


def test_one_trial_in_chromium_with_the_3d_view(live_server, chromium):
    url, server, out = live_server
    page = chromium.new_page(viewport={"width": 1200, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{url}/study?token={TOKEN}")
    page.click("#start:not([disabled])")
    page.wait_for_function("window.study.phase === 'ready'")
    page.check("#show3d")
    page.select_option("#speed", "4")
    page.click("#play")
    page.wait_for_function("window.study.frame > 20")
    page.click("#takeover")
    page.wait_for_function("window.study.phase === 'picking'")
    page.screenshot(path=str(out / "study-page.png"))
    # The 3-D view drew walls from the scan, over the floor and sky: many distinct, non-blank pixels.
    colours = page.evaluate("""() => {
        const src = document.getElementById('view3d');
        const c = document.createElement('canvas'); c.width = src.width; c.height = src.height;
        const ctx = c.getContext('2d'); ctx.drawImage(src, 0, 0);
        const d = ctx.getImageData(0, 0, c.width, c.height).data;
        const seen = new Set(); let blank = 0;
        for (let i = 0; i < d.length; i += 4) {
          if (d[i + 3] === 0 || (d[i] === 0 && d[i + 1] === 0 && d[i + 2] === 0)) blank++;
          seen.add((d[i] >> 3) * 1024 + (d[i + 1] >> 3) * 32 + (d[i + 2] >> 3));
        }
        return {distinct: seen.size, blank: blank / (d.length / 4), quads: window.study.view3dQuads};
    }""")
    assert colours["quads"] > 10 and colours["distinct"] > 20 and colours["blank"] < 0.05, colours
    takeover = page.evaluate("window.study.takeover")
    last_frame = page.evaluate("window.study.frames.at(-1).t")
    assert takeover == last_frame  # no frame past the take-over reached the page
    page.click("#goal-buttons button[data-goal='9']")
    page.wait_for_function("['answered', 'done'].includes(window.study.phase)")
    page.reload()  # a reloaded page carries on with the same participant, at the next trial
    page.wait_for_function("window.study.phase === 'ready'")
    resumed = page.evaluate("[window.study.participant.id, window.study.trialIndex]")
    assert resumed == [next(iter(server.participants)), 1]
    assert len(server.participants) == 1
    assert not errors, errors
    sid = next(iter(server.participants))
    rows = list(csv.DictReader((out / f"participant-{sid}.csv").open()))
    assert len(rows) == 1 and rows[0]["picked"] == "9" and rows[0]["trial"] == "0"
    assert float(rows[0]["takeover_time"]) == pytest.approx(min(takeover, server.drives[rows[0]["drive"]].duration),
                                                            abs=1e-3)
    assert 0 < float(rows[0]["takeover_time"])


@pytest.mark.slow
def test_mount_study_without_a_server_builds_the_default_stimuli(tmp_path):
    """What `lad serve` does: mount_study(app, token=, out_dir=) alone; the default drives are made on first use."""
    app = FastAPI()
    assert mount_study(app, token=TOKEN, out_dir=tmp_path) is None
    client = TestClient(app, headers={"X-Lad-Token": TOKEN})
    assert client.get("/study/api/map").json()["cells"]
    participant = client.post("/study/api/participants", headers={"X-Lad-Token": TOKEN}).json()
    assert participant["trials"] == 20
    trial = client.get(f"/study/api/participants/{participant['id']}/trials/0").json()
    assert [g["id"] for g in trial["goals"]] == [1, 2, 4, 5, 6, 7, 8, 9, 10]
    assert len(list((tmp_path / "stimuli").glob("*.npz"))) == 18


def test_an_answer_on_a_full_disk_is_refused_with_507_and_nothing_written_is_lost(drives, tmp_path):
    """/dev/full stands in for the full disk: every write to it fails with ENOSPC."""
    app, server = make_app(drives, tmp_path)
    client = TestClient(app)
    headers = {"X-Lad-Token": TOKEN}
    sid = client.post("/study/api/participants", headers=headers).json()["id"]
    for k in (0, 1):
        play(client, sid, k)
    url = f"/study/api/participants/{sid}/trials/{{k}}/answer"
    assert client.post(url.format(k=0), headers=headers, json={"goal": 9}).status_code == 200
    participant = tmp_path / f"participant-{sid}.csv"
    before = participant.read_text()
    full = participant.with_name(participant.name + ".tmp")
    full.symlink_to("/dev/full")
    reply = client.post(url.format(k=1), headers=headers, json={"goal": 9})
    assert reply.status_code == 507, reply.text
    assert str(participant) in reply.json()["detail"] and "No space left" in reply.json()["detail"]
    assert participant.read_text() == before and 1 not in server.participants[sid].results  # not counted
    full.unlink(missing_ok=True)
    (tmp_path / "summary.csv.tmp").symlink_to("/dev/full")  # room for the answer, none for the summary
    reply = client.post(url.format(k=1), headers=headers, json={"goal": 9})
    assert reply.status_code == 507 and "was recorded" in reply.json()["detail"]
    assert len(list(csv.DictReader(participant.open()))) == 2
    (tmp_path / "summary.csv.tmp").unlink(missing_ok=True)


def test_the_csv_has_times_to_the_millisecond(drives, tmp_path):
    app, server = make_app(drives, tmp_path)
    client = TestClient(app)
    headers = {"X-Lad-Token": TOKEN}
    sid = client.post("/study/api/participants", headers=headers).json()["id"]
    play(client, sid, 0)
    assert client.post(f"/study/api/participants/{sid}/trials/0/answer", headers=headers, json={"goal": 9}).is_success
    row = next(csv.DictReader((tmp_path / f"participant-{sid}.csv").open()))
    for name in ("takeover_time", "duration"):
        assert len(row[name].partition(".")[2]) <= 3, row[name]  # not 34.30000000000022
