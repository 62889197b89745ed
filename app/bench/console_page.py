"""The console page in headless Chromium, driven as an operator drives it: Chromium's flags,
the emulated gamepad, opening and logging in, the state, waits. Used by ``bench console``
and by the browser tests (``tests/support/console_page.py``); it needs Playwright.
"""

from __future__ import annotations

import time

import httpx

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

# A standard-mapping gamepad whose axes and buttons the test sets with window.__setPad.
EMULATED_GAMEPAD = """
(() => {
  const pad = {id: "Emulated pad (STANDARD GAMEPAD)", index: 0, connected: true, mapping: "standard",
               timestamp: 0, axes: [0, 0, 0, 0],
               buttons: Array.from({length: 17}, () => ({pressed: false, touched: false, value: 0}))};
  let announced = false;
  navigator.getGamepads = () => (announced ? [pad] : [null]);
  window.__setPad = (axes, pressed) => {
    pad.axes = axes.slice();
    pad.buttons.forEach((b, i) => { b.pressed = pressed.includes(i); b.value = b.pressed ? 1 : 0; });
    pad.timestamp = performance.now();
    if (!announced) {
      announced = true;
      const event = new Event("gamepadconnected");
      event.gamepad = pad;
      window.dispatchEvent(event);
    }
  };
})();
"""


def open_console(browser, server, name="admin", password=None, views=True):
    """Log in through the default page (3D views on, in their own renderer process);
    ``views`` waits until both views draw, as an operator starts driving once the cell
    is on screen."""
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    context.add_init_script(EMULATED_GAMEPAD)
    page = context.new_page()
    problems: list[str] = []
    page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(str(e)))
    page.goto(server.http + "/")
    page.get_by_label("Operator").fill(name)
    page.get_by_label("Password").fill(password or server.admin_password)
    page.get_by_role("button", name="Log in").click()
    page.locator("#st-connection", has_text="connected").wait_for(timeout=15000)
    if views:
        wait_for_views(page)
    return context, page, problems


_tokens: dict[int, str] = {}


def session_token(server) -> str:
    """One admin session per server, shared by the tests (logins cost an argon2 hash)."""
    return _tokens.get(server.port) or _tokens.setdefault(server.port, server.login())


def read_state(server):
    """The service's state, read with the shared session."""
    token = session_token(server)
    return httpx.get(server.http + "/api/state", headers={"Authorization": f"Bearer {token}"}).json()


def wait_for(predicate, timeout=10.0, what="condition"):
    """The first true value of ``predicate()``; fails after ``timeout`` [s] naming ``what``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"{what} not met in {timeout} s")


def set_pad(page, axes=(0, 0, 0, 0), buttons=()):
    """Set the emulated pad's axes and pressed buttons (4: LB, the deadman)."""
    page.evaluate("([a, b]) => window.__setPad(a, b)", [list(axes), list(buttons)])


def keep_driving(page, server, axes, done, timeout=15.0) -> dict:
    """Hold LB with ``axes`` until ``done(state)``. After a safety halt (input that arrived
    late while software rendering took the CPU: the robots rightly stop, see the 60 s drive
    test for how often), release and press LB again, as an operator would."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        state = read_state(server)
        if done(state):
            return state
        if state["mode"] == "halted" and state["halt_reason"] != "deadman released":
            set_pad(page, axes=axes, buttons=[])
            wait_for(lambda: read_state(server)["halt_reason"] == "deadman released", what="LB released")
        set_pad(page, axes=axes, buttons=[4])
        time.sleep(0.05)
    state = read_state(server)
    raise AssertionError(f"not done in {timeout} s: mode {state['mode']} ({state['halt_reason']})")


def wait_for_views(page) -> tuple:
    """Both 3D views connected and drawing; their frames (cell, camera)."""
    cell = page.frame_locator("#scene-frame")
    cell.get_by_text("Connected").first.wait_for(timeout=60000)
    cell.locator("canvas").first.wait_for(timeout=60000)
    page.frame_locator("#camera-frame").locator("canvas").first.wait_for(timeout=60000)
    frames = tuple(
        page.locator(f"#{name}").element_handle().content_frame() for name in ("scene-frame", "camera-frame")
    )
    for frame in frames:
        frame.wait_for_function("() => window.lcpSceneFrames && window.lcpSceneFrames() > 0", timeout=60000)
    return frames
