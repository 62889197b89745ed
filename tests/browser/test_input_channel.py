"""The default page's input channel in headless Chromium: the console served through a
loopback proxy that holds its TCP stream for 800 ms in every second, as a poor line's
retransmissions do; its WebRTC peer (no camera: the input channel only) carries the
joystick meanwhile, so the robots run while the websocket is stuck."""

from __future__ import annotations

import re
import time

import httpx
import pytest
from support.console_page import session_token, set_pad, wait_for

from app.bench.tcp_link_proxy import TcpLinkProxy

pytestmark = pytest.mark.slow  # a real server and Chromium, for seconds


def _state(server) -> dict:
    """The state read directly, not through the held proxy."""
    headers = {"Authorization": f"Bearer {session_token(server)}"}
    return httpx.get(server.http + "/api/state", headers=headers).json()


def test_the_console_drives_through_a_held_websocket_on_its_input_channel(browser, live_server) -> None:
    with TcpLinkProxy(
        ("127.0.0.1", live_server.port), delay_ms=5.0, hold_every_s=1.0, hold_ms=800.0
    ) as proxy:
        context = browser.new_context(viewport={"width": 1400, "height": 900})
        from app.bench.console_page import EMULATED_GAMEPAD

        context.add_init_script(EMULATED_GAMEPAD)
        page = context.new_page()
        problems: list[str] = []
        page.on("pageerror", lambda e: problems.append(str(e)))
        try:
            page.goto(f"http://127.0.0.1:{proxy.port}/", timeout=60000)
            page.get_by_label("Operator").fill("admin")
            page.get_by_label("Password").fill(live_server.admin_password)
            page.get_by_role("button", name="Log in").click()
            page.locator("#st-line", has_text="channel").wait_for(timeout=60000)
            set_pad(page, buttons=[])
            time.sleep(0.3)
            set_pad(page, axes=(0.5, 0, 0, 0), buttons=[4])
            # Well inside a hold (begun over 200 ms before), the robots run on fresh input.
            running_in_a_hold = 0
            deadline = time.monotonic() + 30.0
            while running_in_a_hold < 5:
                assert time.monotonic() < deadline, f"not running during holds: {_state(live_server)}"
                began = proxy.held_since
                if began is None or time.monotonic() - began < 0.2:
                    time.sleep(0.02)
                    continue
                state = _state(live_server)
                if proxy.held_since == began and state["mode"] == "running" and state["input_age_ms"] < 100:
                    running_in_a_hold += 1
                    time.sleep(0.6)  # the next hold
                if state["mode"] == "halted" and "release and press" in (state["halt_reason"] or ""):
                    set_pad(page, axes=(0.5, 0, 0, 0), buttons=[])  # a starved page: re-arm
                    time.sleep(0.3)
                    set_pad(page, axes=(0.5, 0, 0, 0), buttons=[4])
            line = wait_for(lambda: page.locator("#st-line").inner_text(), what="the line's figures")
            lost = re.search(r"channel ([\d.]+) % lost", line)
            assert lost is not None and float(lost.group(1)) < 50.0, line
            assert problems == []
        finally:
            context.close()
