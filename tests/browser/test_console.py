"""The console in headless Chromium: log in, drive with a gamepad and the keyboard, stop."""

from __future__ import annotations

import time

import httpx
import pytest
from support.console_page import (
    keep_driving,
    open_console,
    read_state,
    session_token,
    set_pad,
    wait_for,
    wait_for_views,
)

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # a real server and Chromium


def test_the_3d_views_connect_through_the_relay_in_their_own_process(browser, live_server):
    context, page, problems = open_console(browser, live_server)
    try:
        cell, camera = wait_for_views(page)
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
    context, page, problems = open_console(browser, live_server)
    try:
        set_pad(page)  # the pad appears: the prompt goes
        page.locator("#gamepad-prompt").wait_for(state="hidden")
        # The pad's first samples (deadman released) reach the service: an operator presses
        # LB after the page says so; pressed sooner, it would need releasing and pressing again.
        wait_for(
            lambda: read_state(live_server)["halt_reason"] == "deadman released",
            what="the pad's input at the service",
        )
        set_pad(page, buttons=[4])  # LB held: the deadman
        wait_for(
            lambda: read_state(live_server)["mode"] == "running",
            what=f"running after LB ({read_state(live_server)['halt_reason']})",
        )
        start = read_state(live_server)["gr"]["tool_position"]
        # Left stick left: the tool moves to +y.
        keep_driving(
            page, live_server, (-1, 0, 0, 0), lambda s: s["gr"]["tool_position"][1] > start[1] + 0.05
        )
        # Right stick left: closer, and the memory learns it.
        keep_driving(page, live_server, (0, 0, -1, 0), lambda s: s["zoom"]["learned_offset"] < -0.05)
        page.locator("#notices", has_text="added a unit").wait_for(timeout=5000)
        set_pad(page, axes=(-1, 0, 0, 0), buttons=[])  # stick still pushed, deadman released
        wait_for(lambda: read_state(live_server)["halt_reason"] == "deadman released")
        time.sleep(0.3)
        held = read_state(live_server)["gr"]["q"]
        time.sleep(0.5)
        assert read_state(live_server)["gr"]["q"] == pytest.approx(held, abs=1e-9)
        assert not problems, problems
    finally:
        context.close()


def test_estop_button_and_space_latch_the_estop(browser, live_server):
    context, page, problems = open_console(browser, live_server)
    try:
        page.get_by_role("button", name="E-stop", exact=True).click()
        page.locator("#st-mode", has_text="estop").wait_for(timeout=5000)
        page.get_by_role("button", name="Reset e-stop").click()
        page.locator("#st-mode", has_text="halted").wait_for(timeout=5000)
        page.keyboard.press("Space")
        page.locator("#st-mode", has_text="estop").wait_for(timeout=5000)
        assert read_state(live_server)["mode"] == "estop"
        set_pad(page, buttons=[1])  # B on the pad latches it too (already latched: stays)
        time.sleep(0.2)
        assert read_state(live_server)["mode"] == "estop"
        assert not problems, problems
    finally:
        context.close()


def test_a_stop_the_operator_did_not_ask_for_stays_in_the_notices(browser, live_server):
    context, page, problems = open_console(browser, live_server)
    try:
        set_pad(page)
        wait_for(
            lambda: read_state(live_server)["halt_reason"] == "deadman released",
            what="the pad's input at the service",
        )
        set_pad(page, buttons=[4])  # LB held: the deadman
        wait_for(
            lambda: read_state(live_server)["mode"] == "running",
            what=f"running after LB ({read_state(live_server)['halt_reason']})",
        )
        set_pad(page)  # a release the operator chose: no notice for it
        wait_for(lambda: read_state(live_server)["halt_reason"] == "deadman released")
        set_pad(page, buttons=[4])
        wait_for(lambda: read_state(live_server)["mode"] == "running")
        page.keyboard.press("Space")  # the operator's own e-stop: no notice for it either
        page.locator("#st-mode", has_text="estop").wait_for(timeout=5000)
        page.get_by_role("button", name="Reset e-stop").click()
        wait_for(lambda: read_state(live_server)["mode"] == "halted")
        set_pad(page)
        wait_for(lambda: read_state(live_server)["halt_reason"] == "deadman released")
        time.sleep(2.0)  # past the page's own request (STOP_ASKED_MS in static/status-bar.js)
        set_pad(page, buttons=[4])
        wait_for(lambda: read_state(live_server)["mode"] == "running")
        token = session_token(live_server)
        answer = httpx.post(live_server.http + "/api/estop", headers={"Authorization": f"Bearer {token}"})
        assert answer.status_code == 200
        page.locator("#notices", has_text="e-stop: e-stop from the API by admin").wait_for(timeout=5000)
        assert page.locator("#notices li", has_text="deadman released").count() == 0
        assert page.locator("#notices li", has_text="e-stop: ").count() == 1, "only the API's"
        assert not problems, problems
    finally:
        context.close()


def test_keyboard_fallback_moves_the_gr(browser, live_server):
    context, page, problems = open_console(browser, live_server)
    try:
        # The page streams input with the deadman released; once the service has it, Shift.
        wait_for(
            lambda: read_state(live_server)["halt_reason"] == "deadman released",
            what="the page's input at the service",
        )
        page.keyboard.down("Shift")  # held: the deadman
        wait_for(lambda: read_state(live_server)["mode"] == "running")
        start = read_state(live_server)["gr"]["tool_position"]
        page.keyboard.down("KeyE")  # up
        wait_for(lambda: read_state(live_server)["gr"]["tool_position"][2] > start[2] + 0.05)
        page.keyboard.up("KeyE")
        page.keyboard.up("Shift")
        wait_for(lambda: read_state(live_server)["mode"] == "halted")
        assert not problems, problems
    finally:
        context.close()


def test_second_operator_observes_takes_control_and_the_first_is_told(browser, live_server):
    admin = {"Authorization": f"Bearer {live_server.login()}"}
    httpx.post(
        live_server.http + "/api/operators", headers=admin, json={"name": "bob", "password": "bobs-password"}
    ).raise_for_status()
    first_context, first, first_problems = open_console(browser, live_server)
    second_context, second, second_problems = open_console(browser, live_server, "bob", "bobs-password")
    try:
        second.locator("#st-control", has_text="admin").wait_for(timeout=5000)
        assert second.get_by_role("button", name="Take control").is_enabled()
        second.get_by_role("button", name="Take control").click()
        second.locator("#st-control", has_text="you").wait_for(timeout=5000)
        first.locator("#notices", has_text="bob took control").wait_for(timeout=5000)
        first.locator("#st-control", has_text="bob").wait_for(timeout=5000)
        assert read_state(live_server)["operator"] == "bob"
        assert not first_problems and not second_problems, first_problems + second_problems
    finally:
        first_context.close()
        second_context.close()
