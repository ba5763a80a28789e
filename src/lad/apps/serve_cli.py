"""``lad serve``: people in the driver's and the assistant's seats, in a browser (issue 7, thesis §§ 3.1–3.3)."""

from __future__ import annotations

import socket
from pathlib import Path

import typer


def serve(
    *,
    course: str = typer.Option("test", help="A built-in course (lad world list) or a course YAML file."),
    track: int = typer.Option(1, help="The track the drive starts on; then random goals (free driving)."),
    host: str = typer.Option("127.0.0.1", help="Address to listen on (127.0.0.1: this machine only; 0.0.0.0: every "
                             "interface)."),
    allow_host: list[str] = typer.Option([], help="Another name the pages may be opened under (a host name or "
                                         "address of this machine; repeat). The loopback names and --host are "
                                         "always allowed; any other Host is refused (DNS rebinding)."),
    port: int = typer.Option(8000, help="Port to listen on (0: any free port)."),
    wheelchair: str = typer.Option("arta", help="A wheelchair preset (lad wheelchair list) or a spec YAML file."),
    driver: str = typer.Option("person", help="person | optimal | a disability or a disability file "
                                                "NAME.yaml (simulated driver)."),
    disability: str = typer.Option("optimal", help="The impairment a person's stick goes through "
                                                        "('optimal': none; a name or NAME.yaml)."),
    assistant: str = typer.Option("simulated", help="person | none | simulated | remote | model:RUN."),
    model: list[str] = typer.Option([], help="More model:RUN assistants to offer in the pages' menus (repeat)."),
    help_policy: str = typer.Option("threshold", help="When a simulated driver asks for help: always | never | "
                                    "threshold."),
    map_mode: str = typer.Option("scan", "--map", help="The assistant's map: scan (built from the scans) | "
                                 "localisation (the course's map)."),
    safety: str = typer.Option("collision_avoidance", help="collision_avoidance | obstacle_avoidance | off"),
    arbitration: str = typer.Option("ask_for_help", help="ask_for_help | takeover | blend"),
    record: Path = typer.Option(None, help="Record every run as a bag (MCAP) in this directory."),
    corrections: Path = typer.Option(None, help="A person corrects the learned assistant (--assistant model:RUN): "
                                     "at the assistant's page, moving your stick (or Take over, T) drives, letting "
                                     "go hands back; every run is a bag in DIR and the takeovers go into "
                                     "DIR/corrections.json, for lad corrections retrain DIR."),
    round_index: int = typer.Option(1, "--round", help="With --corrections: the correction round (1 corrects a "
                                    "model trained offline; k corrects round k-1's)."),
    study_out: Path = typer.Option(Path("out/study/web"), help="Where the intention-inference study page (/study) "
                                   "writes its participants' CSVs."),
    seed: int = typer.Option(0, help="Seed of the run."),
    foxglove: int = typer.Option(None, help="Also stream the drive's topics to Foxglove / Lichtblick on this port "
                                 "(Foxglove WebSocket on --host, ws://HOST:PORT)."),
) -> None:
    """Serve the teleoperation pages: the simulation runs here at 10 ticks/s; a person drives or assists in a
    browser with a gamepad, the keyboard or an on-screen stick. Prints the URL with the access token.

    Example: lad serve --course test --disability driver-3 --assistant simulated --record out/web

    Example (a phone on the lab's network): lad serve --host 0.0.0.0 --allow-host 192.168.1.20

    Example (a live view in Foxglove, ws://127.0.0.1:8765): lad serve --foxglove 8765

    Example (a person corrects a model, then a next model from the corrections):
    lad serve --course train-office --driver driver-2 --help-policy always --assistant model:out/runs/glad
    --corrections out/people/round-1; then lad corrections retrain out/people/round-1 --base out/bags
    --model out/runs/glad --out out/people/next
    """
    import uvicorn

    from lad.apps.web.runtime import Roles, Teleop
    from lad.apps.web.security import AllowedHosts, is_loopback, new_token
    from lad.apps.web.server import create_app

    roles = Roles(driver=driver, disability=disability, assistant=assistant, help_policy=help_policy)
    recorder = None
    if corrections is not None:
        from lad.apps.web.corrections import CorrectionRecorder
        from lad.core.errors import InputError

        if not assistant.startswith("model:"):
            raise InputError("lad serve", "--assistant", assistant, "model:RUN with --corrections (the learned "
                             "assistant a person corrects: --assistant model:out/runs/glad)")
        recorder = CorrectionRecorder(corrections, round_index=round_index, model=assistant)
        record = recorder.bags_into(record)
    print("preparing the course and the wheelchair ...", flush=True)
    teleop = Teleop.build(course=course, track=track, wheelchair=wheelchair, roles=roles, models=model, seed=seed,
                          map_mode=map_mode, record=record, safety=safety, arbitration=arbitration,
                          corrections=recorder)
    if foxglove is not None:
        from lad.apps.live import LiveView

        teleop.live = LiveView(teleop.triad.course, teleop.triad.spec, port=foxglove, host=host,
                               dt=teleop.lap.dt)
    token = new_token()
    hosts = AllowedHosts.for_listening(host, allow_host)
    app = create_app(teleop, token=token, study_out=study_out, hosts=hosts)
    sock = _listen(host, port)
    bound = sock.getsockname()[1]
    shown = f"[{host}]" if ":" in host else host
    print(f"lad serve: {teleop.triad.course.name}, track {track}, {teleop.triad.spec.name}")
    print(f"  driver:    http://{shown}:{bound}/driver?token={token}")
    print(f"  assistant: http://{shown}:{bound}/assistant?token={token}")
    print(f"  view only: http://{shown}:{bound}/view")
    print(f"  start:     http://{shown}:{bound}/?token={token}")
    print(f"  study:     http://{shown}:{bound}/study?token={token}", flush=True)
    if teleop.live is not None:
        print(f"  foxglove:  ws://{shown}:{teleop.live.port} (Foxglove / Lichtblick: open a Foxglove WebSocket "
              "connection)", flush=True)
    if recorder is not None:
        print(f"  corrections: round {recorder.round} of {assistant} into {recorder.directory} (at the assistant's "
              "page: move your stick to take over, let go to hand back)", flush=True)
        from lad.data.dataset import SplitRule

        name = teleop.triad.course.name
        split = SplitRule().split_of(name)  # where lad corrections retrain puts them by default
        if split != "train":
            print(f"  note: {name} is a {split} course: lad corrections retrain puts its corrections into the "
                  f"{split} split, not into training (serve a training course: --course train-office)", flush=True)
    if not is_loopback(host):
        print(f"  warning: listening beyond this machine; anyone with the token can drive (pages may be opened "
              f"as {hosts.describe()})", flush=True)
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", ws_max_size=65536, ws_ping_interval=5.0))
    try:
        server.run(sockets=[sock])
    finally:
        if teleop.live is not None:
            teleop.live.close()
        if recorder is not None:
            print(recorder.summary(), flush=True)


def _listen(host: str, port: int) -> socket.socket:
    """A listening socket on ``host:port`` (port 0: a free one), so the URL printed has the real port."""
    from lad.core.errors import InputError

    try:
        family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
        sock = socket.socket(family, kind, proto)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
    except OSError as error:
        raise InputError("lad serve", "host/port", f"{host}:{port}", f"a free address to listen on ({error})") from None
    sock.listen(128)
    return sock
