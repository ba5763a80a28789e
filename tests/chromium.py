"""Debian's chromium, headless, driven through the Chrome DevTools Protocol (CDP) over a websocket.

The browser tests click, type and drag in a real chromium: the input goes in as CDP ``Input.dispatch*`` events,
the events a person's mouse and keyboard make, so the page's own handlers (pointer, keyboard, change) run as they
do for a person. A click waits until its element is on the page, visible, enabled and the topmost element at its
centre, and fails if something covers it. Each page gets its own browser context (no cookies or storage shared
between pages). It needs only the ``websockets`` package, which the web app already depends on.

    with Chromium() as browser:
        page = browser.new_page(viewport={"width": 1200, "height": 720})
        page.goto("http://127.0.0.1:8000/driver?token=...")
        page.wait_for_function("window.lad && window.lad.lastTick")
        page.click("#help")
        page.close()
"""

from __future__ import annotations

import base64
import contextlib
import itertools
import json
import queue
import re
import shutil
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

from websockets.sync.client import connect

CHROMIUM = "/usr/bin/chromium"
# Headless, and quiet: no background networking, extensions, component updates or first-run pages. A page in a
# tab of its own keeps its timers and animation frames at full rate, as the one a person looks at does (the
# driver's page sends its stick every 50 ms): no throttling of pages chromium deems in the background, no flooding
# protection against the tests' quick input events, no paint holding after a navigation.
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--hide-scrollbars", "--mute-audio",
        "--no-first-run", "--no-default-browser-check", "--disable-background-networking", "--disable-extensions",
        "--disable-component-update", "--disable-default-apps", "--disable-hang-monitor",
        "--disable-background-timer-throttling", "--disable-backgrounding-occluded-windows",
        "--disable-renderer-backgrounding", "--disable-ipc-flooding-protection", "--disable-back-forward-cache",
        "--disable-features=PaintHolding,Translate,MediaRouter"]
POLL = 0.05  # [s] between two checks of a condition on the page

# The keys the tests press: CDP needs the DOM key name, its code and the Windows virtual key code.
KEYS = {"ArrowUp": 38, "ArrowDown": 40, "ArrowLeft": 37, "ArrowRight": 39, "Escape": 27, "Enter": 13, "Space": 32}

# Whether an element can take a click: on the page, visible, enabled and on top at its centre (scrolled into view).
CLICKABLE = """(selector) => {
    const el = document.querySelector(selector);
    if (!el) return {ok: false, why: 'no element matches'};
    el.scrollIntoView({block: 'center', inline: 'center'});
    const r = el.getBoundingClientRect();
    if (r.width === 0 || r.height === 0 || getComputedStyle(el).visibility === 'hidden')
        return {ok: false, why: 'it is not visible'};
    if (el.disabled) return {ok: false, why: 'it is disabled'};
    const x = r.x + r.width / 2, y = r.y + r.height / 2, top = document.elementFromPoint(x, y);
    if (!top) return {ok: false, why: 'its centre is outside the viewport'};
    if (!(el === top || el.contains(top)))
        return {ok: false, why: 'another element covers it: ' + top.outerHTML.slice(0, 80)};
    return {ok: true, x, y};
}"""

VISIBLE = """(selector) => {
    const el = document.querySelector(selector);
    if (!el) return false;
    const r = el.getBoundingClientRect();
    return r.width > 0 && r.height > 0 && getComputedStyle(el).visibility !== 'hidden';
}"""

SELECT = """([selector, value]) => {
    const el = document.querySelector(selector);
    if (!el || el.tagName !== 'SELECT') return 'no <select> matches';
    const option = Array.from(el.options).find(o => o.value === value);
    if (!option) return 'no option ' + JSON.stringify(value) + ' (options: ' +
        Array.from(el.options).map(o => o.value).join(', ') + ')';
    option.selected = true;
    el.dispatchEvent(new Event('input', {bubbles: true}));
    el.dispatchEvent(new Event('change', {bubbles: true}));
    return '';
}"""

FUNCTION = re.compile(r"^\s*(async\s+)?(function\b|\([^()]*\)\s*=>|\w+\s*=>)")
UNSERIALIZABLE = {"Infinity": float("inf"), "-Infinity": float("-inf"), "NaN": float("nan"), "-0": -0.0}


class ChromiumError(RuntimeError):
    """Chromium refused a command, or a script on the page threw."""


class _Connection:
    """One DevTools websocket: commands wait for their answer; events go to the listeners of their channel."""

    def __init__(self, url: str):
        self._exit = contextlib.ExitStack()  # closes the websocket
        self._socket = self._exit.enter_context(connect(url, max_size=None, open_timeout=30))
        self._ids = itertools.count(1)
        self._answers: dict[int, queue.Queue] = {}
        self._listeners: dict[tuple[str | None, str], list[Callable[[dict], None]]] = {}
        self.closed: str | None = None  # why the connection ended, once it has
        self.listener_errors: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def send(self, method: str, channel: str | None = None, timeout: float = 30.0, **params) -> dict:
        if self.closed:
            raise ChromiumError(f"{method}: {self.closed}")
        ident = next(self._ids)
        answer: queue.Queue = queue.Queue(maxsize=1)
        self._answers[ident] = answer
        message = {"id": ident, "method": method, "params": params}
        if channel is not None:
            message["sessionId"] = channel
        self._socket.send(json.dumps(message))
        try:
            reply = answer.get(timeout=timeout)
        except queue.Empty:
            raise TimeoutError(f"chromium did not answer {method} within {timeout} s") from None
        finally:
            self._answers.pop(ident, None)
        if "error" in reply:
            raise ChromiumError(f"{method}: {reply['error'].get('message')} {reply['error'].get('data', '')}")
        return reply["result"]

    def on(self, channel: str | None, event: str, listener: Callable[[dict], None]) -> None:
        self._listeners.setdefault((channel, event), []).append(listener)

    def _read(self) -> None:
        try:
            for raw in self._socket:
                message = json.loads(raw)
                if "id" in message:
                    waiting = self._answers.get(message["id"])
                    if waiting is not None:
                        waiting.put(message)
                    continue
                for listener in self._listeners.get((message.get("sessionId"), message["method"]), []):
                    try:
                        listener(message["params"])
                    except Exception as error:  # a test's handler failed: keep reading for the others
                        self.listener_errors.append(f"{message['method']}: {error!r}")
        except Exception as error:  # the browser went away
            self.closed = repr(error)
        self.closed = self.closed or "chromium closed its DevTools connection"
        for waiting in list(self._answers.values()):  # those waiting for an answer fail now, not at their timeout
            with contextlib.suppress(queue.Full):  # its answer came before the end
                waiting.put_nowait({"error": {"message": self.closed}})

    def close(self) -> None:
        self._exit.close()


class Chromium:
    """A headless chromium with a DevTools endpoint; a context manager that closes the browser and its profile."""

    def __init__(self, executable: str = CHROMIUM, args: list[str] | None = None, timeout: float = 60.0):
        self._profile = Path(tempfile.mkdtemp(prefix="lad-chromium-"))
        log = (self._profile / "chromium.log").open("wb")
        self._process = subprocess.Popen(
            [executable, *(ARGS if args is None else args), "--remote-debugging-port=0",
             f"--user-data-dir={self._profile}", "about:blank"], stdout=log, stderr=subprocess.STDOUT)
        log.close()
        port_file, deadline = self._profile / "DevToolsActivePort", time.monotonic() + timeout
        while not (port_file.exists() and len(port_file.read_text().split()) == 2):
            if self._process.poll() is not None or time.monotonic() > deadline:
                self._process.kill()
                raise ChromiumError(f"{executable} did not open its DevTools port within {timeout} s:\n"
                                    + (self._profile / "chromium.log").read_text(errors="replace")[-2000:])
            time.sleep(POLL)
        port, path = port_file.read_text().split()
        self.endpoint = f"127.0.0.1:{port}"
        self._connection = _Connection(f"ws://{self.endpoint}{path}")

    def new_page(self, viewport: dict | None = None, device_scale_factor: float = 1.0,
                 has_touch: bool = False) -> Page:
        """A blank tab in a fresh browser context, its viewport ``{"width", "height"}`` [CSS px] (1280 x 720)."""
        viewport = viewport or {"width": 1280, "height": 720}
        context = self._connection.send("Target.createBrowserContext")["browserContextId"]
        target = self._connection.send("Target.createTarget", url="about:blank", browserContextId=context)["targetId"]
        channel = self._connection.send("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
        page = Page(self._connection, channel, target, context)
        page.send("Page.enable")
        page.send("Runtime.enable")
        page.send("Emulation.setFocusEmulationEnabled", enabled=True)  # every page has the focus, as if in front
        page.send("Emulation.setDeviceMetricsOverride", width=viewport["width"], height=viewport["height"],
                  deviceScaleFactor=device_scale_factor, mobile=False, screenWidth=viewport["width"],
                  screenHeight=viewport["height"])
        if has_touch:
            page.send("Emulation.setTouchEmulationEnabled", enabled=True, maxTouchPoints=1)
        return page

    def close(self) -> None:
        try:
            self._connection.send("Browser.close", timeout=10)
        except (ChromiumError, TimeoutError, OSError):
            pass
        self._connection.close()
        try:
            self._process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait(timeout=10)
        shutil.rmtree(self._profile, ignore_errors=True)
        if self._connection.listener_errors:
            raise ChromiumError("page event handlers failed: " + "; ".join(self._connection.listener_errors))

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class Page:
    """One tab: navigation, scripts, waits, and a person's input (mouse, keyboard) as CDP input events."""

    def __init__(self, connection: _Connection, channel: str, target: str, context: str):
        self._connection, self._channel, self._target, self._context = connection, channel, target, context
        self._loaded = threading.Event()
        connection.on(channel, "Page.loadEventFired", lambda _: self._loaded.set())
        self.keyboard = Keyboard(self)
        self.mouse = Mouse(self)

    def send(self, method: str, timeout: float = 30.0, **params) -> dict:
        return self._connection.send(method, self._channel, timeout, **params)

    def on(self, event: str, handler: Callable[[str], None]) -> None:
        """``"pageerror"``: ``handler(message)`` for each uncaught exception or unhandled rejection on the page."""
        if event != "pageerror":
            raise ValueError(f"unknown page event {event!r}: only 'pageerror'")

        def exception_thrown(params: dict) -> None:
            details = params["exceptionDetails"]
            handler(details.get("exception", {}).get("description") or details.get("text", "error"))

        self._connection.on(self._channel, "Runtime.exceptionThrown", exception_thrown)

    def goto(self, url: str, timeout: float = 30_000) -> None:
        """Load ``url`` and wait for its load event (``timeout`` in ms, as every timeout of a page)."""
        self._loaded.clear()
        answer = self.send("Page.navigate", timeout / 1000, url=url)
        if answer.get("errorText"):
            raise ChromiumError(f"could not load {url}: {answer['errorText']}")
        self._wait_loaded(url, timeout)

    def reload(self, timeout: float = 30_000) -> None:
        self._loaded.clear()
        self.send("Page.reload", timeout / 1000)
        self._wait_loaded("the reloaded page", timeout)

    def _wait_loaded(self, what: str, timeout: float) -> None:
        if not self._loaded.wait(timeout / 1000):
            raise TimeoutError(f"{what} did not finish loading within {timeout / 1000:g} s")

    def evaluate(self, script: str, arg=None):
        """The value of a JavaScript expression, or of a function (``"(x) => ..."``, maybe async) called with
        ``arg`` (JSON, with ``inf`` as Infinity); awaits promises. Raises ``ChromiumError`` if the script throws."""
        expression = f"({script})({json.dumps(arg)})" if FUNCTION.match(script) else script
        return self._evaluate(expression)

    def _evaluate(self, expression: str, timeout: float = 30.0):
        answer = self.send("Runtime.evaluate", timeout, expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in answer:
            details = answer["exceptionDetails"]
            raise ChromiumError(f"{expression[:80]!r} threw: "
                                + (details.get("exception", {}).get("description") or details.get("text", "")))
        result = answer["result"]
        if "unserializableValue" in result:
            return UNSERIALIZABLE.get(result["unserializableValue"], result["unserializableValue"])
        return result.get("value")

    def wait_for_function(self, script: str, timeout: float = 30_000, arg=None):
        """Wait until the script's value (as ``evaluate`` gives it) is truthy; that value. ``timeout`` [ms].

        The page checks it itself, every ``POLL`` seconds on its own timer, in one call: no round trip per check
        that would compete with the page's own timers on a busy machine, and no dependence on animation frames
        (which a browser delays under load, and a test may stop)."""
        check = f"({script})({json.dumps(arg)})" if FUNCTION.match(script) else f"({script})"
        waiting = f"""(async () => {{
            const deadline = performance.now() + {float(timeout)};
            for (;;) {{
                const value = await {check};
                if (value) return {{done: true, value}};
                if (performance.now() > deadline) return {{done: false}};
                await new Promise(resolve => setTimeout(resolve, {POLL * 1000:g}));
            }}
        }})()"""
        answer = self._evaluate(waiting, timeout / 1000 + 30)
        if not answer["done"]:
            raise TimeoutError(f"{script[:200]!r} ({arg!r}) stayed false for {timeout / 1000:g} s")
        return answer["value"]

    def wait_for_selector(self, selector: str, state: str = "visible", timeout: float = 30_000) -> None:
        if state != "visible":
            raise ValueError(f"state {state!r}: only 'visible'")
        self.wait_for_function(VISIBLE, timeout, selector)

    def wait_for_timeout(self, timeout: float) -> None:
        time.sleep(timeout / 1000)

    def _query(self, selector: str, script: str):
        """``script`` (JavaScript using ``el``) on the element ``selector`` matches; fails if none does."""
        found = self.evaluate(f"(s) => {{ const el = document.querySelector(s); "
                              f"return el ? {{value: {script}}} : null; }}", selector)
        if found is None:
            raise ChromiumError(f"no element matches {selector!r}")
        return found.get("value")

    def text_content(self, selector: str) -> str:
        return self._query(selector, "el.textContent")

    def get_attribute(self, selector: str, name: str) -> str | None:
        return self._query(selector, f"el.getAttribute({json.dumps(name)})")

    def is_hidden(self, selector: str) -> bool:
        """True if no element matches or it is not visible (no box, or ``visibility: hidden``)."""
        return not self.evaluate(VISIBLE, selector)

    def bounding_box(self, selector: str) -> dict:
        """``{"x", "y", "width", "height"}`` of the element in the viewport [CSS px]."""
        return self._query(selector, "(({x, y, width, height}) => ({x, y, width, height}))"
                                     "(el.getBoundingClientRect())")

    def click(self, selector: str, timeout: float = 30_000) -> None:
        """A left click at the element's centre, once it can take one (see ``CLICKABLE``)."""
        deadline = time.monotonic() + timeout / 1000
        while not (state := self.evaluate(CLICKABLE, selector))["ok"]:
            if time.monotonic() > deadline:
                raise TimeoutError(f"could not click {selector!r} within {timeout / 1000:g} s: {state['why']}")
            time.sleep(POLL)
        self.mouse.click(state["x"], state["y"])

    def check(self, selector: str, timeout: float = 30_000) -> None:
        """Click a checkbox that is not checked yet; fails if it is not checked afterwards."""
        if not self._query(selector, "el.checked"):
            self.click(selector, timeout)
        if not self._query(selector, "el.checked"):
            raise ChromiumError(f"clicking {selector!r} did not check it")

    def select_option(self, selector: str, value: str) -> None:
        """Select the option of a ``<select>`` by value and fire its ``input`` and ``change`` events."""
        problem = self.evaluate(SELECT, [selector, value])
        if problem:
            raise ChromiumError(f"{selector!r}: {problem}")

    def screenshot(self, path: str) -> None:
        """The viewport as a PNG file."""
        Path(path).write_bytes(base64.b64decode(self.send("Page.captureScreenshot", format="png")["data"]))

    def close(self) -> None:
        self._connection.send("Target.closeTarget", targetId=self._target)
        self._connection.send("Target.disposeBrowserContext", browserContextId=self._context)


class Mouse:
    """The page's mouse: positions in the viewport [CSS px], the left button."""

    def __init__(self, page: Page):
        self._page, self._x, self._y, self._pressed = page, 0.0, 0.0, False

    def _event(self, kind: str, **params) -> None:
        self._page.send("Input.dispatchMouseEvent", type=kind, x=self._x, y=self._y, **params)

    def move(self, x: float, y: float, steps: int = 1) -> None:
        """Move in ``steps`` equal moves, as a hand does (each one a ``pointermove`` on the page)."""
        x0, y0 = self._x, self._y
        for i in range(1, steps + 1):
            self._x, self._y = x0 + (x - x0) * i / steps, y0 + (y - y0) * i / steps
            self._event("mouseMoved", button="left" if self._pressed else "none", buttons=int(self._pressed))

    def down(self) -> None:
        self._pressed = True
        self._event("mousePressed", button="left", buttons=1, clickCount=1)

    def up(self) -> None:
        self._pressed = False
        self._event("mouseReleased", button="left", buttons=0, clickCount=1)

    def click(self, x: float, y: float) -> None:
        self.move(x, y)
        self.down()
        self.up()


class Keyboard:
    """The page's keyboard, for the keys in ``KEYS``."""

    def __init__(self, page: Page):
        self._page = page

    def _event(self, kind: str, key: str) -> None:
        if key not in KEYS:
            raise ValueError(f"key {key!r} is not in tests.chromium.KEYS ({', '.join(KEYS)}); add its key code")
        name = " " if key == "Space" else key
        self._page.send("Input.dispatchKeyEvent", type=kind, key=name, code=key, windowsVirtualKeyCode=KEYS[key],
                        nativeVirtualKeyCode=KEYS[key])

    def down(self, key: str) -> None:
        self._event("rawKeyDown", key)

    def up(self, key: str) -> None:
        self._event("keyUp", key)
