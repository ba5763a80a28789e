"""The pages in a real browser (Debian's chromium through Playwright): drive with the keyboard, ask for help."""

from __future__ import annotations

import math
import os

import pytest

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]

if not os.path.exists(CHROMIUM):
    pytest.skip(f"no {CHROMIUM} (apt-get install chromium; `make test` does it where it can)",
                allow_module_level=True)
sync_playwright = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install "
                                      "playwright, in the dev extra)").sync_playwright


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield browser
        browser.close()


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
    start = wait_ticks(page, 3)
    assert not start["failsafe"]["driver_stale"]  # the page answers every tick
    page.keyboard.down("ArrowUp")
    moved = wait_ticks(page, 15)
    page.keyboard.up("ArrowUp")
    assert moved["intended"][0] == 1.0  # the key is full forward on the stick
    assert math.dist(moved["pose"][:2], start["pose"][:2]) > 0.1  # [m]
    # The on-screen stick: dragged up and to the left is forward and turning left.
    box = page.locator("#stick").bounding_box()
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
    header = page.locator("header").bounding_box()
    assert header["height"] <= 40, header  # one line (it wrapped into five)
    board = page.locator("#map").bounding_box()
    assert board["width"] >= 370 and board["height"] >= 300, board  # (it was about 90 px wide)
    assert page.evaluate("document.documentElement.scrollWidth") <= 390
    for element in ("#stick", "#help"):
        box = page.locator(element).bounding_box()
        assert box["x"] >= 0 and box["x"] + box["width"] <= 390, (element, box)
    page.close()


def test_the_3d_view_does_not_cover_the_map(server, browser):
    page = browser.new_page(viewport={"width": 1200, "height": 720})
    page.goto(f"{server.base}/assistant?token={server.token}")
    page.wait_for_function("window.lad && window.lad.lastTick", timeout=10_000)
    page.click("#show3d")
    page.wait_for_function("!document.getElementById('view3d').hidden", timeout=5_000)
    board, panel = page.locator("#map").bounding_box(), page.locator("#view3d").bounding_box()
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
    assert page.locator("#notice").bounding_box()["height"] > 60  # not small header text over a blank map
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
