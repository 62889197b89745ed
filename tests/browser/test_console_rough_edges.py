"""The console page's rough edges (issue 15 section 2), each in headless Chromium against
the real service: the session-ended close, bad frames, failed requests, announcements,
touch, and readable plot labels."""

from __future__ import annotations

import re
import time

import pytest
from support.console_page import open_console
from support.served_app import ADMIN_PASSWORD

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # a real server and Chromium


def test_a_1008_close_goes_back_to_the_login_form_with_the_reason(browser, live_server):
    # The page's websocket closed with 1008, as the service does when the session ends:
    # Playwright's websocket route in front of the real one closes the page's side.
    context = browser.new_context()
    page = context.new_page()
    routes = []
    try:

        def through(route):
            route.connect_to_server()
            routes.append(route)

        page.route_web_socket(re.compile(r".*/ws$"), through)
        page.goto(live_server.http + "/")
        page.get_by_label("Operator").fill("admin")
        page.get_by_label("Password").fill(ADMIN_PASSWORD)
        page.get_by_role("button", name="Log in").click()
        page.locator("#st-connection", has_text="connected").wait_for(timeout=15000)
        routes[-1].close(code=1008, reason="session ended")
        page.locator("#login-view").wait_for(state="visible", timeout=5000)
        assert "session ended" in page.locator("#login-error").inner_text()
        time.sleep(2.0)  # and it does not reconnect behind the form
        assert len(routes) == 1
    finally:
        context.close()


def test_a_bad_frame_does_not_kill_the_page(browser, live_server):
    context = browser.new_context()
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    routes = []

    def through(route):
        server = route.connect_to_server()
        routes.append((route, server))

    page.route_web_socket(re.compile(r".*/ws$"), through)
    try:
        page.goto(live_server.http + "/")
        page.get_by_label("Operator").fill("admin")
        page.get_by_label("Password").fill(ADMIN_PASSWORD)
        page.get_by_role("button", name="Log in").click()
        page.locator("#st-connection", has_text="connected").wait_for(timeout=15000)
        route, _ = routes[-1]
        route.send("{not json")
        route.send('{"type": "state"}')  # parses, but is not a state
        page.locator("#notices", has_text="ignored").first.wait_for(timeout=5000)
        tick = page.locator("#st-late").inner_text()
        page.wait_for_function(
            f"() => document.getElementById('st-late').textContent !== '{tick}'"
            " || document.getElementById('st-zoom').textContent !== ''",
            timeout=5000,
        )
        assert page.locator("#st-connection").inner_text() == "connected"  # still streaming
        assert errors == []
    finally:
        context.close()


def test_a_failed_rest_estop_and_a_failed_fetch_show_an_error(browser, live_server):
    context = browser.new_context()
    page = context.new_page()
    page.route_web_socket(re.compile(r".*/ws$"), lambda route: route.close(code=1011))
    page.route("**/api/estop", lambda route: route.abort())
    page.route("**/api/tools", lambda route: route.abort())
    try:
        page.goto(live_server.http + "/")
        page.get_by_label("Operator").fill("admin")
        page.get_by_label("Password").fill(ADMIN_PASSWORD)
        page.get_by_role("button", name="Log in").click()
        page.locator("#error", has_text="cannot read the tools").wait_for(timeout=10000)
        page.get_by_role("button", name="E-stop", exact=True).click()  # no websocket: REST
        page.get_by_role("alert").filter(has_text="E-STOP NOT SENT").wait_for(timeout=5000)
        assert page.locator("#st-connection").inner_text().startswith("offline, retrying in")
    finally:
        context.close()


def test_only_mode_and_halt_changes_are_announced(browser, live_server):
    context, page, problems = open_console(browser, live_server)
    try:
        assert page.locator('[role="status"]').count() == 1
        assert page.locator("#status-bar[role], #status-bar[aria-live]").count() == 0
        page.evaluate("""() => { window.__announced = 0;
            new MutationObserver((m) => { window.__announced += m.length; })
              .observe(document.querySelector('[role="status"]'),
                       {childList: true, characterData: true, subtree: true}); }""")
        time.sleep(2.0)  # 100 states arrive, the mode stays "halted: no input yet"/"deadman"
        assert page.evaluate("window.__announced") <= 1
        page.get_by_role("button", name="E-stop", exact=True).click()
        page.get_by_role("status").filter(has_text="E-stop").wait_for(timeout=5000)
        assert not problems, problems
    finally:
        context.close()


def test_the_touch_pad_works_with_touch_events(browser, live_server):
    context = browser.new_context(has_touch=True, viewport={"width": 1400, "height": 900})
    page = context.new_page()
    try:
        page.goto(live_server.http + "/?views=off")
        page.get_by_label("Operator").fill("admin")
        page.get_by_label("Password").fill(ADMIN_PASSWORD)
        page.get_by_role("button", name="Log in").click()
        page.locator("#st-connection", has_text="connected").wait_for(timeout=15000)
        box = page.locator("#touch-deadman").bounding_box()
        cdp = context.new_cdp_session(page)
        point = {"x": box["x"] + box["width"] / 2, "y": box["y"] + box["height"] / 2, "id": 1}
        cdp.send("Input.dispatchTouchEvent", {"type": "touchStart", "touchPoints": [point]})
        page.locator("#st-deadman", has_text="held").wait_for(timeout=3000)
        time.sleep(0.5)  # held: it stays held (no emulated mouse, no cancel)
        assert page.locator("#st-deadman").inner_text() == "held"
        cdp.send("Input.dispatchTouchEvent", {"type": "touchEnd", "touchPoints": []})
        page.locator("#st-deadman", has_text="released").wait_for(timeout=3000)
        page.locator("#touch-deadman").hover()  # and with a mouse, through pointer events
        page.mouse.down()
        page.locator("#st-deadman", has_text="held").wait_for(timeout=3000)
        page.mouse.up()
        page.locator("#st-deadman", has_text="released").wait_for(timeout=3000)
    finally:
        context.close()


def test_flat_plot_values_get_distinct_axis_labels(browser, live_server):
    context = browser.new_context()
    page = context.new_page()
    try:
        page.goto(live_server.http + "/static/index.html")
        labels = page.evaluate("""async () => {
            const { axisRange, labelDigits } = await import('/static/plot.js');
            const [lo, hi] = axisRange(1.0, 1.0);
            const d = labelDigits(lo, hi);
            return [lo, (lo + hi) / 2, hi].map((v) => v.toFixed(d)); }""")
        assert len(set(labels)) == 3, labels
        assert labels[1] == "1.0000"
    finally:
        context.close()
