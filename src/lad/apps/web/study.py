"""The intention-inference study in the browser: routes added to a FastAPI app by :func:`mount_study`.

A participant opens ``/study?token=...``; the page enrols them (the thesis' protocol: four interface
combinations in a counterbalanced order, five trials each, three recurring goals scored), plays every trial's
drive back under its combination (the map built from the scans and the wheelchair on it; the driver's stick as
a ghost on the assistant's stick when haptic pairing is on; the seated human's head turned by the driver's gaze
when gaze is on; an optional first-person 3-D view), and posts the moment of the take-over and the goal picked.
The server scores every answer, appends it to ``out_dir/participant-<id>.csv`` and rewrites
``out_dir/summary.csv`` and ``out_dir/summary.md`` over every participant so far.

Routes (all under ``/study``):

- ``GET /study`` the page; ``GET /study/static/...`` its files (``study.js``, ``study.css``, ``view3d.js``);
- ``GET /study/api/map`` the map built from the scans: occupied cells of a grid;
- ``POST /study/api/participants`` (token) enrols a new participant: id and trial count;
- ``GET /study/api/participants/{id}`` where a participant stands (the next unanswered trial, pending take-overs), so a
  reloaded page resumes instead of starting a new participant;
- ``GET /study/api/participants/{id}/trials/{k}`` trial ``k``: its combination, cues and the numbered goals;
- ``WS /study/api/participants/{id}/trials/{k}/play?token=...&speed=2`` (token) plays the drive: one frame per tick,
  paced to ``speed`` times real time, with only the cues the combination shows; the page sends
  ``{"type": "takeover"}`` and the server answers with the take-over time it recorded (the time of the last frame
  it sent), so no frame after the take-over — where the goal becomes obvious — ever reaches the page;
- ``POST /study/api/participants/{id}/trials/{k}/answer`` (token) ``{"goal": id}`` once the trial was taken over;
- ``GET /study/api/summary`` the summary table so far.

Every ``/study/api`` route needs the token, in the ``X-Lad-Token`` header or the ``token`` query parameter
(403 without it; the play socket is accepted and closed with 4403); only the page and its static files are
public. Bodies are parsed strictly (at most 4 KiB, JSON without NaN or infinities: 413 or 422). The play
socket closes with a code that says why: 4403 (token), 4404 (no such trial), 4409 (played already), 1003 (a
binary frame), 1007 (not JSON), 1009 (too large). An answer that cannot be written (a full disk) is refused
with 507 and not counted, so the participant can answer again once there is room; what was written before
stays whole (files are replaced, never rewritten in place).
"""

from __future__ import annotations

import asyncio
import math
import secrets
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from fastapi import APIRouter, Depends, FastAPI, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from lad.apps.web.security import (
    MAX_MESSAGE_BYTES,
    WS_CONFLICT,
    WS_NOT_FOUND,
    WS_REFUSED,
    MessageError,
    close_reason,
    install_json_errors,
    parse_json,
    presented_token,
    require_token,
    token_matches,
)
from lad.evaluate.study.protocol import COMBINATIONS, ProtocolConfig, Trial, participant_trials
from lad.evaluate.study.scores import (
    TrialResult,
    participants_markdown,
    read_results_csv,
    replace_text,
    summarise,
    summary_markdown,
    write_results_csv,
    write_summary,
)
from lad.evaluate.study.simulate import drives_by_goal
from lad.evaluate.study.stimuli import Drive
from lad.world.course import Course

STATIC = Path(__file__).parent / "static"
SCAN_STRIDE = 4  # every 4th of the 720 channels goes to the page (180 beams, 2° apart)
MAP_RESOLUTION = 0.1  # [m] cells of the map built from the scans


def scan_map(drives: Sequence[Drive], course: Course, *, resolution: float = MAP_RESOLUTION, min_hits: int = 2,
             tick_stride: int = 2) -> dict:
    """The map a SLAM run over the drives would show: grid cells [``resolution`` m] hit by at least ``min_hits``
    beam endpoints, over the course's extent. Returns ``{"resolution", "origin": [x, y], "width", "height",
    "cells": [flat index, ...]}`` (row-major from the bottom row)."""
    ox, oy = course.grid.origin.x, course.grid.origin.y
    extent_w, extent_h = course.grid.size_m
    w, h = int(math.ceil(extent_w / resolution)), int(math.ceil(extent_h / resolution))
    counts = np.zeros(w * h, dtype=np.int64)
    for d in drives:
        scan = d.scan[::tick_stride].astype(np.float64)  # (T', 720)
        pose = d.pose[::tick_stride]
        angles = 2 * np.pi * np.arange(scan.shape[1]) / scan.shape[1]
        ok = np.isfinite(scan) & (scan > 0)
        scan = np.where(ok, scan, 0.0)
        world = pose[:, 2:3] + angles[None]
        x = pose[:, 0:1] + scan * np.cos(world)
        y = pose[:, 1:2] + scan * np.sin(world)
        cols = np.floor((x[ok] - ox) / resolution).astype(np.int64)
        rows = np.floor((y[ok] - oy) / resolution).astype(np.int64)
        inside = (cols >= 0) & (cols < w) & (rows >= 0) & (rows < h)
        counts += np.bincount(rows[inside] * w + cols[inside], minlength=w * h)
    return {"resolution": resolution, "origin": [ox, oy], "width": w, "height": h,
            "cells": np.flatnonzero(counts >= min_hits).tolist()}


def _rounded(values: np.ndarray, digits: int) -> list:
    return np.round(np.asarray(values, dtype=np.float64), digits).tolist()


def trial_payload(trial: Trial, drive: Drive, course: Course, goals: Sequence[int]) -> dict:
    """What the page gets about one trial before playing it: its combination, cues and the numbered goals —
    never the true goal, and none of the drive's frames (they come one by one over the playback socket)."""
    return {"index": trial.index, "combination": trial.combination, "cues": sorted(COMBINATIONS[trial.combination]),
            "goals": [{"id": int(g), "x": course.goals[g].x, "y": course.goals[g].y, "yaw": course.goals[g].yaw}
                      for g in goals],
            "scan": {"angle_min": 0.0, "angle_increment": 2 * math.pi * SCAN_STRIDE / drive.scan.shape[1],
                     "range_max": drive.range_max}}


def frame_payloads(trial: Trial, drive: Drive) -> list[dict]:
    """The drive's frames as the playback socket sends them: time, pose and the decimated scan (invalid readings
    as 0, JSON has no inf or nan), plus the stick and the gaze only when the combination shows them."""
    cues = COMBINATIONS[trial.combination]
    scan = drive.scan[:, ::SCAN_STRIDE].astype(np.float64)
    scan = np.where(np.isfinite(scan), scan, 0.0)
    columns = {"t": _rounded(drive.time, 2), "pose": _rounded(drive.pose, 3), "scan": _rounded(scan, 2)}
    if "haptic" in cues:
        columns["stick"] = _rounded(drive.stick, 3)
    if "gaze" in cues:
        columns["gaze"] = _rounded(drive.gaze, 3)
    return [{"type": "frame", "i": i, **{name: values[i] for name, values in columns.items()}}
            for i in range(drive.n_ticks)]


@dataclass(frozen=True)
class Answer:
    """A participant's answer: the goal they picked (the take-over time is the server's, from the playback)."""

    goal: int

    @classmethod
    def parse(cls, body: bytes) -> Answer:
        """An answer from a request body ``{"goal": <integer>}`` (at most 4 KiB).

        Raises:
            HTTPException: 413 too large, 422 not such an object.
        """
        if len(body) > MAX_MESSAGE_BYTES:
            raise HTTPException(413, f"an answer of {len(body)} bytes: at most {MAX_MESSAGE_BYTES}")
        try:
            message = parse_json(body)
        except MessageError as error:
            raise HTTPException(422, f"the answer is not JSON the study reads: {error}") from None
        goal = message.get("goal") if isinstance(message, dict) else None
        if isinstance(goal, bool) or not isinstance(goal, int):
            raise HTTPException(422, f"expected {{\"goal\": <the goal's number>}}, got {str(message)[:80]}")
        return cls(goal=goal)


@dataclass
class Participant:
    """One participant's trials and answers."""

    id: str
    number: int
    trials: list[Trial]
    results: dict[int, TrialResult] = field(default_factory=dict)
    takeovers: dict[int, float] = field(default_factory=dict)  # trial -> [s] of the drive when taken over


class StudyServer:
    """The study's state: drives, candidate goals, participants, and the results written to ``out_dir``.

    Args:
        course: the course the drives were driven on.
        drives: the stimuli.
        goals: the candidate goals shown numbered (default: the drives' goals).
        out_dir: where the CSVs and the summary go.
        seed: the study's seed (orders and goals of the participants).
        protocol: trials per combination and analysed goals.
    """

    def __init__(self, course: Course, drives: Sequence[Drive], *, goals: Sequence[int] | None = None,
                 out_dir: Path, seed: int = 0, protocol: ProtocolConfig | None = None):
        self.course = course
        self.drives = {d.name: d for d in drives}
        self.goals = tuple(sorted(goals if goals is not None else {d.goal for d in drives}))
        self.out_dir = Path(out_dir)
        self.seed = seed
        self.protocol = protocol or ProtocolConfig()
        self.by_goal = drives_by_goal(drives)
        self.participants: dict[str, Participant] = {}
        self.map = scan_map(drives, course)
        self._lock = threading.Lock()
        self._next = len(list(self.out_dir.glob("participant-*.csv"))) if self.out_dir.exists() else 0

    @classmethod
    def build(cls, course: Course, drives: Sequence[Drive], *, goals: Sequence[int] | None = None, out_dir: Path,
              seed: int = 0) -> StudyServer:
        """A server over the given drives."""
        return cls(course, drives, goals=goals, out_dir=out_dir, seed=seed)

    @classmethod
    def default(cls, out_dir: Path, *, cache: Path | None = None, seed: int = 0) -> StudyServer:
        """A server over the default stimuli: the tremor driver's drives on the test course (generated once,
        cached in ``cache``, default ``out_dir/stimuli``)."""
        from lad.evaluate.study.stimuli import StimulusSpec, generate_drives
        from lad.world.catalogue import get_course

        spec = StimulusSpec(seed=seed)
        drives = generate_drives(spec, cache or Path(out_dir) / "stimuli")
        return cls(get_course(spec.course), drives, goals=spec.goals, out_dir=out_dir, seed=seed)

    def new_participant(self) -> Participant:
        """A new participant: the next row of the counterbalancing square."""
        with self._lock:
            number = self._next
            self._next += 1
            sid = f"p{number + 1:02d}-{secrets.token_hex(3)}"
            trials = participant_trials(number, self.by_goal, seed=self.seed, config=self.protocol)
            participant = self.participants[sid] = Participant(sid, number, trials)
        return participant

    def participant(self, sid: str) -> Participant:
        """The participant ``sid`` (404 when unknown)."""
        if sid not in self.participants:
            raise HTTPException(404, f"no participant {sid!r}: start one with POST /study/api/participants")
        return self.participants[sid]

    def trial(self, sid: str, k: int) -> tuple[Participant, Trial]:
        """Trial ``k`` of a participant (404 when out of range)."""
        participant = self.participant(sid)
        if not 0 <= k < len(participant.trials):
            raise HTTPException(404, f"trial {k} out of range 0..{len(participant.trials) - 1}")
        return participant, participant.trials[k]

    def take_over(self, sid: str, k: int, time: float) -> float:
        """Record the take-over of trial ``k`` at ``time`` [s of the drive] (once; the first one stands)."""
        participant, _ = self.trial(sid, k)
        with self._lock:
            return participant.takeovers.setdefault(k, float(time))

    def answer(self, sid: str, k: int, answer: Answer) -> TrialResult:
        """Score and record an answer (409 before the take-over or when answered already, 422 for a bad goal)."""
        participant, trial = self.trial(sid, k)
        if answer.goal not in self.goals:
            raise HTTPException(422, f"goal {answer.goal}: expected one of {list(self.goals)}")
        drive = self.drives[trial.drive]
        with self._lock:
            if k in participant.results:
                raise HTTPException(409, f"trial {k} of {sid} is answered already")
            if k not in participant.takeovers:
                raise HTTPException(409, f"trial {k} of {sid} has not been played to its take-over yet")
            result = TrialResult(participant=sid, trial=k, combination=trial.combination, drive=trial.drive,
                                 goal=trial.goal, picked=int(answer.goal),
                                 takeover_time=round(min(participant.takeovers[k], drive.duration), 3),
                                 duration=drive.duration, analysed=trial.analysed)
            participant.results[k] = result
            path = self.out_dir / f"participant-{sid}.csv"
            try:
                write_results_csv([participant.results[i] for i in sorted(participant.results)], path)
            except OSError as error:
                del participant.results[k]  # not counted: the participant answers again once there is room
                raise HTTPException(507, f"could not write {path}: {error.strerror or error}; the answer was "
                                         "not recorded: free some space and answer again") from None
            try:
                self._write_summary()
            except OSError as error:  # the answer is safe in its participant's file; the summary is redone
                raise HTTPException(507, f"the answer was recorded in {path}, but the summary in {self.out_dir} "
                                         f"could not be written: {error.strerror or error}; free some "
                                         "space (the next answer rewrites it)") from None
        return result

    def all_results(self) -> list[TrialResult]:
        """Every answer in ``out_dir`` (earlier runs of the server included)."""
        out = []
        for path in sorted(self.out_dir.glob("participant-*.csv")):
            out += read_results_csv(path)
        return out

    def _write_summary(self) -> None:
        results = self.all_results()
        summary = summarise(results, list(COMBINATIONS))
        write_summary(summary, self.out_dir / "summary.csv")
        n_people = len({r.participant for r in results})
        replace_text(self.out_dir / "summary.md",
                     f"# Intention-inference study: {n_people} participant(s), {len(results)} trial(s)\n\n"
                     f"Analysed trials (the recurring goals):\n\n{summary_markdown(summary)}\n"
                     f"IIHS per participant:\n\n{participants_markdown(results, list(COMBINATIONS))}")


async def read_body(request: Request, limit: int = MAX_MESSAGE_BYTES) -> bytes:
    """A request's body, read no further than ``limit`` bytes (413 beyond: a flood is not held in memory)."""
    body = bytearray()
    async for chunk in request.stream():
        body += chunk
        if len(body) > limit:
            raise HTTPException(413, f"a body of more than {limit} bytes: at most {limit}")
    return bytes(body)


async def play_trial(ws: WebSocket, server: StudyServer, sid: str, k: int, speed: float) -> None:
    """Stream trial ``k``'s frames at ``speed`` times real time until the participant sends ``{"type":
    "takeover"}`` or the drive ends; the take-over time is the time of the last frame sent. Messages sent:
    ``frame`` (see :func:`frame_payloads`), then ``{"type": "takeover", "time": s, "ended": bool}``."""
    participant, trial = server.trial(sid, k)
    drive = server.drives[trial.drive]
    frames = frame_payloads(trial, drive)
    loop = asyncio.get_running_loop()
    start = loop.time()
    receiver = asyncio.ensure_future(ws.receive())
    shown, asked = 0.0, False
    try:
        for frame, t in zip(frames, drive.time, strict=True):
            delay = start + t / speed - loop.time()
            if delay > 0:
                done, _ = await asyncio.wait({receiver}, timeout=delay)
                if done:
                    if _play_message(receiver.result()) == "takeover":
                        asked = True
                        break
                    receiver = asyncio.ensure_future(ws.receive())  # anything else is ignored
            await ws.send_json(frame)
            shown = float(frame["t"])  # the time the page saw (rounded to 10 ms)
        time = shown if asked else drive.duration
        await ws.send_json({"type": "takeover", "time": server.take_over(sid, k, time), "ended": not asked})
    finally:
        receiver.cancel()


class PlayClosed(Exception):
    """The play socket must close with ``code`` (a frame it cannot read, or the page went away)."""

    def __init__(self, code: int, reason: str = ""):
        super().__init__(reason)
        self.code, self.reason = code, reason


def _play_message(received: dict) -> str | None:
    """The ``type`` of a message the page sent on the play socket (``None``: a JSON value without one).

    Raises:
        WebSocketDisconnect: the page went away.
        PlayClosed: a binary frame (1003), not JSON (1007), or too large (1009).
    """
    if received["type"] == "websocket.disconnect":
        raise WebSocketDisconnect(received.get("code", 1000))
    text = received.get("text")
    if text is None:
        raise PlayClosed(1003, "binary frames are not understood: send {\"type\": \"takeover\"}")
    try:
        message = parse_json(text)
    except MessageError as error:
        raise PlayClosed(1009 if "bytes: at most" in str(error) else 1007, str(error)) from None
    return message.get("type") if isinstance(message, dict) else None


def mount_study(app: FastAPI, *, token: str, out_dir: Path, server: StudyServer | None = None) -> StudyServer | None:
    """Add the study's routes (under ``/study``) to ``app``.

    Args:
        app: the FastAPI app.
        token: the secret a participant's page must send to enrol a participant and to answer.
        out_dir: where the participants' CSVs and the summary are written.
        server: the study (its drives); default: the default stimuli, generated on the first request.

    Returns:
        ``server`` (None when the default is built lazily).
    """
    if not token:
        raise ValueError("mount_study needs a non-empty token")
    out_dir = Path(out_dir)
    holder: dict[str, StudyServer] = {} if server is None else {"server": server}
    lock = threading.Lock()

    def study() -> StudyServer:
        with lock:
            if "server" not in holder:
                holder["server"] = StudyServer.default(out_dir)
            return holder["server"]

    install_json_errors(app)
    page_router = APIRouter(prefix="/study")
    router = APIRouter(prefix="/study", dependencies=[Depends(require_token(token))])

    @page_router.get("", include_in_schema=False)
    def page() -> FileResponse:
        return FileResponse(STATIC / "study.html")

    @router.get("/api/map")
    def get_map() -> dict:
        s = study()
        return {**s.map, "extent": list(s.course.grid.size_m)}

    @router.post("/api/participants")
    def post_participant() -> dict:
        participant = study().new_participant()
        return {"id": participant.id, "trials": len(participant.trials),
                "combinations": list(dict.fromkeys(t.combination for t in participant.trials))}

    @router.get("/api/participants/{sid}")
    def get_participant(sid: str) -> dict:
        participant = study().participant(sid)
        pending = [k for k in range(len(participant.trials)) if k not in participant.results]
        return {"id": participant.id, "trials": len(participant.trials), "next": pending[0] if pending else None,
                "takeovers": {str(k): t for k, t in participant.takeovers.items() if k not in participant.results}}

    @router.get("/api/participants/{sid}/trials/{k}")
    def get_trial(sid: str, k: int) -> dict:
        s = study()
        participant, trial = s.trial(sid, k)
        return {**trial_payload(trial, s.drives[trial.drive], s.course, s.goals), "of": len(participant.trials),
                "answered": k in participant.results}

    # A WebSocket route outside the token-checking router: it is accepted first and then closed with a code
    # the page can read (a browser sees nothing of a handshake refused with HTTP 403).
    @page_router.websocket("/api/participants/{sid}/trials/{k}/play")
    async def play(ws: WebSocket, sid: str, k: str) -> None:
        await ws.accept()
        if not token_matches(presented_token(ws), token):
            await ws.close(code=WS_REFUSED, reason="a valid token is needed: open the URL the server printed")
            return
        s = study()
        try:
            k = int(k) if k.isascii() and k.isdigit() and len(k) < 10 else -1
            participant, _ = s.trial(sid, k)
            speed = float(ws.query_params.get("speed", "1"))
        except (HTTPException, ValueError):
            await ws.close(code=WS_NOT_FOUND, reason=close_reason(f"no trial {k} in participant {sid!r}, or a bad "
                                                                   "speed"))
            return
        if k in participant.takeovers:
            await ws.close(code=WS_CONFLICT, reason=f"trial {k} was played to its take-over already")
            return
        try:
            await play_trial(ws, s, sid, k, min(max(speed, 0.25), 8.0) if math.isfinite(speed) else 1.0)
        except WebSocketDisconnect:
            return  # the page went away before the take-over: the trial can be played again
        except PlayClosed as closing:
            await ws.close(code=closing.code, reason=close_reason(closing.reason))
            return
        await ws.close()

    @router.post("/api/participants/{sid}/trials/{k}/answer")
    async def post_answer(sid: str, k: int, request: Request) -> dict:
        answer = Answer.parse(await read_body(request))
        s = study()
        await asyncio.to_thread(s.answer, sid, k, answer)
        participant = s.participant(sid)
        return {"recorded": True, "next": k + 1 if k + 1 < len(participant.trials) else None}

    @router.get("/api/summary")
    def get_summary() -> dict:
        summary = summarise(study().all_results(), list(COMBINATIONS))
        return {"combinations": [{"combination": c.combination, "n": c.n,
                                  **{name: {"mean": _num(st.mean), "std": _num(st.std), "ci95": _num(st.ci95)}
                                     for name, st in (("accuracy", c.accuracy),
                                                      ("fraction_of_time", c.fraction_of_time),
                                                      ("iihs", c.iihs))}} for c in summary]}

    app.include_router(page_router)
    app.include_router(router)
    app.mount("/study/static", StaticFiles(directory=STATIC), name="study-static")
    return server


def _num(x: float) -> float | None:
    return x if math.isfinite(x) else None
