"""The pages in a real browser (Debian's chromium through its DevTools protocol): drive with the keyboard, ask for
help."""

from __future__ import annotations

import math
import os
import time

import pytest
from tests.chromium import CHROMIUM, Chromium

if not os.path.exists(CHROMIUM):
    pytest.skip(f"no {CHROMIUM} (apt-get install chromium; `make test` does it where it can)",
                allow_module_level=True)


@pytest.fixture(scope="module")
def browser():
    with Chromium() as chromium:
        yield chromium


def last_tick(page):
    return page.evaluate("window.lad && window.lad.lastTick")


def wait_ticks(page, n):
    first = last_tick(page)["tick"]
    page.wait_for_function(f"window.lad.lastTick && window.lad.lastTick.tick >= {first + n}", timeout=10_000)
    return last_tick(page)


def test_drive_with_the_keyboard_and_ask_for_help(server, browser, tmp_path):
    page = browser.new_page(viewport={"width": 1200, "height": 720})
    errors = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(f"{server.base}/driver?token={server.token}")
    page.wait_for_function("window.lad && window.lad.lastTick", timeout=10_000)
    # The roles menu: a person drives, the simulated assistant helps; a new run from the track's start.
    page.click("summary")
    page.select_option("#role-driver", "person")
    page.select_option("#role-disability", "optimal")
    page.select_option("#role-assistant", "simulated")
    page.click("#apply-roles")
    page.click("#new-run")
    page.wait_for_function("window.lad.lastTick.roles.assistant === 'simulated' && window.lad.lastTick.tick < 20",
                           timeout=10_000)
    # The new run latched the dead-man switch; the page's stick at rest releases it once its inputs count again.
    page.wait_for_function("!window.lad.lastTick.failsafe.driver_latched", timeout=10_000)
    start = wait_ticks(page, 3)
    assert not start["failsafe"]["driver_stale"]  # the page answers every tick
    page.keyboard.down("ArrowUp")
    moved = wait_ticks(page, 15)
    page.keyboard.up("ArrowUp")
    assert moved["intended"][0] == 1.0  # the key is full forward on the stick
    assert math.dist(moved["pose"][:2], start["pose"][:2]) > 0.1  # [m]
    # The on-screen stick: dragged up and to the left is forward and turning left.
    box = page.bounding_box("#stick")
    centre = (box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.move(*centre)
    page.mouse.down()
    page.mouse.move(centre[0] - 0.3 * box["width"], centre[1] - 0.3 * box["height"], steps=4)
    dragged = wait_ticks(page, 3)
    page.mouse.up()
    assert dragged["intended"][0] > 0.5 and dragged["intended"][1] > 0.5
    page.click("#help")
    helped = wait_ticks(page, 5)
    assert helped["help"] and helped["steering"] == 1  # the assistant steers
    assert helped["arbitrated"][1] == helped["assistant"]  # the angular command is the assistant's
    assert page.get_attribute("#help", "aria-pressed") == "true"
    shot = tmp_path / "driver.png"
    page.screenshot(path=str(shot))
    assert shot.stat().st_size > 10_000
    page.click("#help")
    assert not errors, errors
    page.close()


# Stops the page's animation frames, as a hidden tab has none and a busy machine delays them: the page's frame
# loop ends at its next frame, which sets window.framesStopped.
STOP_FRAMES = "() => { window.requestAnimationFrame = () => { window.framesStopped = true; return 0; }; }"


def test_the_stick_sent_is_the_one_held_now_even_without_animation_frames(server, browser):
    """The page reads the keys when it sends its input, not only when it draws: with no animation frames at all,
    a key pressed still drives and a key let go still stops the chair (the stick was read at frames only, so a
    key let go while frames lagged kept driving until the next frame)."""
    page = browser.new_page(viewport={"width": 1200, "height": 720})
    page.goto(f"{server.base}/driver?token={server.token}")
    page.wait_for_function("window.lad && window.lad.lastTick", timeout=10_000)
    page.click("summary")
    page.select_option("#role-driver", "person")
    page.click("#apply-roles")
    page.wait_for_function("window.lad.lastTick.roles.driver === 'person' && "
                           "!window.lad.lastTick.failsafe.driver_latched", timeout=10_000)
    page.evaluate(STOP_FRAMES)
    page.wait_for_function("window.framesStopped === true", timeout=10_000)
    page.keyboard.down("ArrowUp")
    held = page.wait_for_function("window.lad.lastTick.intended[0] === 1 && window.lad.lastTick", timeout=10_000)
    page.keyboard.up("ArrowUp")
    # Stopped by the key let go, not by the failsafe (which latches on a stale link).
    let_go = page.wait_for_function("window.lad.lastTick.intended[0] === 0 && "
                                    "!window.lad.lastTick.failsafe.driver_latched && window.lad.lastTick",
                                    timeout=10_000)
    assert let_go["tick"] > held["tick"]
    page.close()


def test_a_page_without_the_token_is_refused(server, browser):
    page = browser.new_page()
    page.goto(f"{server.base}/driver")
    page.wait_for_function("document.getElementById('link').textContent.startsWith('refused')", timeout=10_000)
    page.wait_for_timeout(500)
    assert last_tick(page) is None  # never connected, so never drove
    page.close()


def test_the_assistant_page_shows_the_scan_built_map(server, browser):
    page = browser.new_page(viewport={"width": 1200, "height": 720})
    errors = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(f"{server.base}/assistant?token={server.token}")
    page.wait_for_function("window.lad && window.lad.lastTick", timeout=10_000)
    wait_ticks(page, 12)  # a map picture comes every 10 ticks
    assert page.text_content("#mapmode") == "built from the scans"
    assert page.evaluate("window.lad.state.scan.length") == 720
    page.click("#show3d")  # the optional 3-D panel: shown if view3d.js is installed, else a note; never an error
    page.wait_for_function("!document.getElementById('view3d').hidden || "
                           "document.getElementById('error').textContent.includes('3-D')", timeout=5_000)
    assert not errors, errors
    page.close()


def test_the_view_page_watches_without_controls(server, browser):
    page = browser.new_page()
    page.goto(f"{server.base}/view")
    page.wait_for_function("window.lad && window.lad.lastTick", timeout=10_000)
    assert page.is_hidden("#takeover") and page.is_hidden("details.control")
    assert "cannot drive" in page.text_content(".hint")
    page.close()


def test_the_driver_page_fits_a_phone(server, browser):
    """390 x 844 (a phone held upright): the header stays one line, the map takes the screen's width, and the
    stick and the help button are on the page without sideways scrolling."""
    page = browser.new_page(viewport={"width": 390, "height": 844}, device_scale_factor=2, has_touch=True)
    page.goto(f"{server.base}/driver?token={server.token}")
    page.wait_for_function("window.lad && window.lad.lastTick", timeout=10_000)
    header = page.bounding_box("header")
    assert header["height"] <= 40, header  # one line (it wrapped into five)
    board = page.bounding_box("#map")
    assert board["width"] >= 370 and board["height"] >= 300, board  # (it was about 90 px wide)
    assert page.evaluate("document.documentElement.scrollWidth") <= 390
    for element in ("#stick", "#help"):
        box = page.bounding_box(element)
        assert box["x"] >= 0 and box["x"] + box["width"] <= 390, (element, box)
    page.close()


def test_the_3d_view_does_not_cover_the_map(server, browser):
    page = browser.new_page(viewport={"width": 1200, "height": 720})
    page.goto(f"{server.base}/assistant?token={server.token}")
    page.wait_for_function("window.lad && window.lad.lastTick", timeout=10_000)
    page.click("#show3d")
    page.wait_for_function("!document.getElementById('view3d').hidden", timeout=5_000)
    board, panel = page.bounding_box("#map"), page.bounding_box("#view3d")
    assert board["y"] + board["height"] <= panel["y"] + 1, (board, panel)  # below the map, not over it
    assert board["height"] >= 300
    page.close()


@pytest.mark.parametrize("path", ["/assistant", "/driver"])
def test_a_page_without_the_token_says_what_to_do(server, browser, path):
    page = browser.new_page(viewport={"width": 1200, "height": 720})
    page.goto(f"{server.base}{path}")
    page.wait_for_selector("#notice", state="visible", timeout=10_000)
    text = page.text_content("#notice")
    assert "token" in text and "lad serve" in text and f"{path}?token=" in text
    assert page.bounding_box("#notice")["height"] > 60  # not small header text over a blank map
    page.goto(f"{server.base}{path}?token=wrong")
    page.wait_for_selector("#notice", state="visible", timeout=10_000)
    assert "token" in page.text_content("#notice")
    page.close()


def test_the_study_page_without_the_token_names_both_servers(server, browser):
    page = browser.new_page()
    page.goto(f"{server.base}/study")
    page.wait_for_function("document.getElementById('status').textContent.includes('token')", timeout=10_000)
    text = page.text_content("#status")
    assert "lad serve" in text and "lad study serve" in text
    page.close()


def take_over(page, key, seconds):
    """Hold ``key`` on the assistant's page until the person has led for ``seconds``, as a person would: when the
    page says the failsafe took their say away (a stale moment on a loaded machine), let go once and press again.
    Returns the ``(tick, the page's "driving" text)`` seen while the person led."""
    led, first = [], None  # first: the first tick led since the key went down
    page.keyboard.down(key)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        tick, text = page.evaluate("[window.lad.lastTick, document.getElementById('leader').textContent]")
        if tick["failsafe"]["assistant_latched"]:
            page.keyboard.up(key)
            page.wait_for_function("!window.lad.lastTick.failsafe.assistant_latched", timeout=10_000)
            page.keyboard.down(key)
            first = None
        elif tick["supervision"]["lead"] == "person":
            led.append((tick, text))
            first = tick["tick"] if first is None else first
            if tick["tick"] - first >= 10 * seconds:  # [ticks of 0.1 s]
                break
        page.wait_for_timeout(50)
    page.keyboard.up(key)
    return led


def test_a_person_corrects_a_learned_assistant_and_retrain_builds_the_next_model(browser, tiny_model, launch_serve,
                                                                                  tmp_path):
    """`lad serve --corrections`: a person at the assistant's page holds an arrow key for 3 s while a tiny GLAD
    assists driver-1; the page shows them driving and their burden; the run's bag and corrections.json become,
    through `lad corrections retrain`, a dataset with the round's corrections and a next model."""
    from lad.apps.cli import main
    from lad.data.corrections import read_corrections
    from lad.data.dataset import LadDataset

    base, run = tiny_model
    directory = tmp_path / "round-1"
    arguments = ["--course", "train-apartment", "--driver", "driver-1", "--help-policy", "always", "--assistant",
                 f"model:{run}", "--corrections", str(directory), "--study-out", str(tmp_path / "study")]
    with launch_serve(arguments, directory) as server:
        page = browser.new_page(viewport={"width": 1200, "height": 720})
        errors = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.goto(f"{server.base}/assistant?token={server.token}")
        page.wait_for_function("window.lad && window.lad.lastTick && window.lad.lastTick.supervision",
                               timeout=10_000)
        wait_ticks(page, 10)
        assert page.text_content("#leader") == "model" and not page.is_hidden("#supervision")
        assert "Move your stick to take over" in page.text_content(".hint")
        led = take_over(page, "ArrowRight", 3.0)  # the person steers right: they drive
        # Their stick drives, on both axes (the assistant steers), and the page says so.
        assert any(m["takeover"] and m["steering"] == 1 and m["arbitrated"] == [0.0, -1.0] for m, _ in led)
        assert any(text == "person (correction)" for _, text in led)
        page.wait_for_function("window.lad.lastTick.supervision.lead === 'model'", timeout=5_000)  # let go
        after = wait_ticks(page, 10)["supervision"]
        # One takeover, unless the loaded machine let the page's link go stale (300 ms) and the failsafe took the
        # lead away meanwhile; every takeover is a correction either way.
        assert after["takeovers"] >= 1 and after["corrections"] == after["takeovers"] and 0 < after["fraction"] < 1
        assert "takeovers/min" in page.text_content("#burden")
        page.click("summary")
        page.click("#new-run")  # the run's bag closes
        page.wait_for_function("window.lad.lastTick.recording === 'web-002'", timeout=10_000)
        assert not errors, errors
        page.close()
    spans = read_corrections(directory)["bags"]["web-001"]
    assert len(spans) == after["takeovers"]
    corrected = sum(end - start for start, end in spans)  # [s]
    # A span runs from the first tick led to the last tick engaged: the lead had one more tick at each end.
    assert corrected + 0.2 * len(spans) == pytest.approx(after["takeover_s"], abs=0.05)
    if len(spans) == 1:
        assert 2.5 <= corrected <= 5.0  # the 3 s the key was held, give or take the page's timers
    out = tmp_path / "next"
    assert main(["corrections", "retrain", str(directory), "--base", str(base), "--model", str(run), "--out",
                 str(out)]) == 0
    episodes = LadDataset(out / "dataset").episodes
    assert sum(e["round"] == 1 for e in episodes) == len(spans) and any(e["round"] == 0 for e in episodes)
    assert (out / "run" / "model.onnx").is_file()
