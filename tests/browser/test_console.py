"""The console in headless Chromium: log in, drive with a gamepad and the keyboard, stop."""

from __future__ import annotations

import time

import httpx
import pytest
from browser_setup import EMULATED_GAMEPAD
from served_app import ADMIN_PASSWORD

pytestmark = pytest.mark.browser


def _open_console(browser, server, name="admin", password=ADMIN_PASSWORD, views=True):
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
    page.get_by_label("Password").fill(password)
    page.get_by_role("button", name="Log in").click()
    page.locator("#st-connection", has_text="connected").wait_for(timeout=15000)
    if views:
        _wait_for_views(page)
    return context, page, problems


_tokens: dict[int, str] = {}


def _state(server):
    """The service's state, read with one session per server (logins cost an argon2 hash)."""
    token = _tokens.get(server.port) or _tokens.setdefault(server.port, server.login())
    return httpx.get(server.http + "/api/state", headers={"Authorization": f"Bearer {token}"}).json()


def _wait(predicate, timeout=10.0, what="condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"{what} not met in {timeout} s")


def _pad(page, axes=(0, 0, 0, 0), buttons=()):
    page.evaluate("([a, b]) => window.__setPad(a, b)", [list(axes), list(buttons)])


def _keep_driving(page, server, axes, done, timeout=15.0) -> dict:
    """Hold LB with ``axes`` until ``done(state)``. After a safety halt (input that arrived
    late while software rendering took the CPU: the robots rightly stop, see the 60 s drive
    test for how often), release and press LB again, as an operator would."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        state = _state(server)
        if done(state):
            return state
        if state["mode"] == "halted" and state["halt_reason"] != "deadman released":
            _pad(page, axes=axes, buttons=[])
            _wait(lambda: _state(server)["halt_reason"] == "deadman released", what="LB released")
        _pad(page, axes=axes, buttons=[4])
        time.sleep(0.05)
    state = _state(server)
    raise AssertionError(f"not done in {timeout} s: mode {state['mode']} ({state['halt_reason']})")


def _wait_for_views(page) -> tuple:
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


def test_the_3d_views_connect_through_the_relay_in_their_own_process(browser, live_server):
    context, page, problems = _open_console(browser, live_server)
    try:
        cell, camera = _wait_for_views(page)
        for frame in (cell, camera):  # another site: Chromium's own renderer process for them
            assert frame.url.startswith(f"http://localhost:{live_server.port}/scene/t/")
        # The camera view is a clean image: no viser panel, no viser notice.
        assert page.frame_locator("#camera-frame").get_by_text("Connected").count() == 0 or (
            not page.frame_locator("#camera-frame").get_by_text("Connected").first.is_visible()
        )
        for frame in ("#scene-frame", "#camera-frame"):
            notice = page.frame_locator(frame).get_by_text("Software WebGL rendering detected")
            assert notice.count() == 0
        page.locator("#render-note", has_text="software").wait_for(timeout=5000)  # ours, once
        page.get_by_label("Show 3D views").uncheck()
        assert page.locator("#scene-frame").get_attribute("src") == "about:blank"
        assert not problems, problems
    finally:
        context.close()


def test_gamepad_drives_the_gr_teaches_the_zoom_and_the_deadman_stops_it(browser, live_server):
    context, page, problems = _open_console(browser, live_server)
    try:
        _pad(page)  # the pad appears: the prompt goes
        page.locator("#gamepad-prompt").wait_for(state="hidden")
        # The pad's first samples (deadman released) reach the service: an operator presses
        # LB after the page says so; pressed sooner, it would need releasing and pressing again.
        _wait(
            lambda: _state(live_server)["halt_reason"] == "deadman released",
            what="the pad's input at the service",
        )
        _pad(page, buttons=[4])  # LB held: the deadman
        _wait(
            lambda: _state(live_server)["mode"] == "running",
            what=f"running after LB ({_state(live_server)['halt_reason']})",
        )
        start = _state(live_server)["gr"]["tool_position"]
        # Left stick left: the tool moves to +y.
        _keep_driving(
            page, live_server, (-1, 0, 0, 0), lambda s: s["gr"]["tool_position"][1] > start[1] + 0.05
        )
        # Right stick left: closer, and the memory learns it.
        _keep_driving(page, live_server, (0, 0, -1, 0), lambda s: s["zoom"]["learned_offset"] < -0.05)
        page.locator("#notices", has_text="added a unit").wait_for(timeout=5000)
        _pad(page, axes=(-1, 0, 0, 0), buttons=[])  # stick still pushed, deadman released
        _wait(lambda: _state(live_server)["halt_reason"] == "deadman released")
        time.sleep(0.3)
        held = _state(live_server)["gr"]["q"]
        time.sleep(0.5)
        assert _state(live_server)["gr"]["q"] == pytest.approx(held, abs=1e-9)
        assert not problems, problems
    finally:
        context.close()


def test_estop_button_and_space_latch_the_estop(browser, live_server):
    context, page, problems = _open_console(browser, live_server)
    try:
        page.get_by_role("button", name="E-stop", exact=True).click()
        page.locator("#st-mode", has_text="estop").wait_for(timeout=5000)
        page.get_by_role("button", name="Reset e-stop").click()
        page.locator("#st-mode", has_text="halted").wait_for(timeout=5000)
        page.keyboard.press("Space")
        page.locator("#st-mode", has_text="estop").wait_for(timeout=5000)
        assert _state(live_server)["mode"] == "estop"
        _pad(page, buttons=[1])  # B on the pad latches it too (already latched: stays)
        time.sleep(0.2)
        assert _state(live_server)["mode"] == "estop"
        assert not problems, problems
    finally:
        context.close()


def test_a_stop_the_operator_did_not_ask_for_stays_in_the_notices(browser, live_server):
    context, page, problems = _open_console(browser, live_server)
    try:
        _pad(page)
        _wait(
            lambda: _state(live_server)["halt_reason"] == "deadman released",
            what="the pad's input at the service",
        )
        _pad(page, buttons=[4])  # LB held: the deadman
        _wait(
            lambda: _state(live_server)["mode"] == "running",
            what=f"running after LB ({_state(live_server)['halt_reason']})",
        )
        _pad(page)  # a release the operator chose: no notice for it
        _wait(lambda: _state(live_server)["halt_reason"] == "deadman released")
        _pad(page, buttons=[4])
        _wait(lambda: _state(live_server)["mode"] == "running")
        page.keyboard.press("Space")  # the operator's own e-stop: no notice for it either
        page.locator("#st-mode", has_text="estop").wait_for(timeout=5000)
        page.get_by_role("button", name="Reset e-stop").click()
        _wait(lambda: _state(live_server)["mode"] == "halted")
        _pad(page)
        _wait(lambda: _state(live_server)["halt_reason"] == "deadman released")
        time.sleep(2.0)  # past the page's own request (STOP_ASKED_MS in static/console.js)
        _pad(page, buttons=[4])
        _wait(lambda: _state(live_server)["mode"] == "running")
        token = _tokens[live_server.port]
        answer = httpx.post(live_server.http + "/api/estop", headers={"Authorization": f"Bearer {token}"})
        assert answer.status_code == 200
        page.locator("#notices", has_text="e-stop: e-stop from the API by admin").wait_for(timeout=5000)
        assert page.locator("#notices li", has_text="deadman released").count() == 0
        assert page.locator("#notices li", has_text="e-stop: ").count() == 1, "only the API's"
        assert not problems, problems
    finally:
        context.close()


def test_keyboard_fallback_moves_the_gr(browser, live_server):
    context, page, problems = _open_console(browser, live_server)
    try:
        # The page streams input with the deadman released; once the service has it, Shift.
        _wait(
            lambda: _state(live_server)["halt_reason"] == "deadman released",
            what="the page's input at the service",
        )
        page.keyboard.down("Shift")  # held: the deadman
        _wait(lambda: _state(live_server)["mode"] == "running")
        start = _state(live_server)["gr"]["tool_position"]
        page.keyboard.down("KeyE")  # up
        _wait(lambda: _state(live_server)["gr"]["tool_position"][2] > start[2] + 0.05)
        page.keyboard.up("KeyE")
        page.keyboard.up("Shift")
        _wait(lambda: _state(live_server)["mode"] == "halted")
        assert not problems, problems
    finally:
        context.close()


def test_second_operator_observes_takes_control_and_the_first_is_told(browser, live_server):
    admin = {"Authorization": f"Bearer {live_server.login()}"}
    httpx.post(
        live_server.http + "/api/operators", headers=admin, json={"name": "bob", "password": "bobs-password"}
    ).raise_for_status()
    first_context, first, first_problems = _open_console(browser, live_server)
    second_context, second, second_problems = _open_console(browser, live_server, "bob", "bobs-password")
    try:
        second.locator("#st-control", has_text="admin").wait_for(timeout=5000)
        assert second.get_by_role("button", name="Take control").is_enabled()
        second.get_by_role("button", name="Take control").click()
        second.locator("#st-control", has_text="you").wait_for(timeout=5000)
        first.locator("#notices", has_text="bob took control").wait_for(timeout=5000)
        first.locator("#st-control", has_text="bob").wait_for(timeout=5000)
        assert _state(live_server)["operator"] == "bob"
        assert not first_problems and not second_problems, first_problems + second_problems
    finally:
        first_context.close()
        second_context.close()
