"""The console's Population section in headless Chromium against the real service: an
admin keeps an operator out of the population (and back in, from the keyboard) with the
operator's "in population" checkbox; a refused change is undone and alerted; an operator
who is no admin does not see the section."""

from __future__ import annotations

import httpx
import pytest
from support.console_page import session_token

pytestmark = [pytest.mark.browser, pytest.mark.slow]  # a real server and Chromium


def _admin_headers(server) -> dict[str, str]:
    return {"Authorization": f"Bearer {session_token(server)}"}


def _create_operator(server, name: str, password: str) -> None:
    answer = httpx.post(
        server.http + "/api/operators",
        headers=_admin_headers(server),
        json={"name": name, "password": password},
    )
    answer.raise_for_status()


def _in_population(server) -> dict[str, bool]:
    """Who is in the population, read over REST as an admin."""
    answer = httpx.get(server.http + "/api/operators", headers=_admin_headers(server))
    answer.raise_for_status()
    return {operator["name"]: operator["in_population"] for operator in answer.json()}


def _logged_in_page(browser, server, name: str, password: str):
    """A fresh page of the default console (its 3D views on) logged in as ``name``, with the
    page's errors."""
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    page = context.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(server.http + "/")
    page.get_by_label("Operator").fill(name)
    page.get_by_label("Password").fill(password)
    page.get_by_role("button", name="Log in").click()
    page.locator("#st-connection", has_text="connected").wait_for(timeout=15000)
    return context, page, errors


def test_an_admin_keeps_an_operator_out_of_the_population_from_the_console(browser, live_server):
    _create_operator(live_server, "bob", "bobs-password")
    context, page, errors = _logged_in_page(browser, live_server, "admin", live_server.admin_password)
    try:
        section = page.get_by_role("region", name="Population")
        bob = section.get_by_role("checkbox", name="bob in population")
        bob.wait_for(timeout=10000)
        assert bob.is_checked() and section.get_by_role("checkbox", name="admin in population").is_checked()

        bob.uncheck()
        page.locator("#notices", has_text="bob's memories no longer teach the population").wait_for(
            timeout=5000
        )
        assert _in_population(live_server) == {"admin": True, "bob": False}
        assert not bob.is_checked()

        bob.focus()  # and back in from the keyboard
        page.keyboard.press("Space")
        page.locator("#notices", has_text="bob's memories teach the population again").wait_for(timeout=5000)
        assert _in_population(live_server) == {"admin": True, "bob": True}
        assert bob.is_checked()

        # A change the service refuses is undone on the page and said in the error line.
        page.route(
            "**/api/operators/bob",
            lambda route: route.fulfill(
                status=403, content_type="application/json", body='{"detail": "admin only"}'
            ),
        )
        bob.click()
        page.get_by_role("alert").filter(
            has_text="could not remove bob from the population: admin only"
        ).wait_for(timeout=5000)
        assert bob.is_checked() and bob.is_enabled()
        assert _in_population(live_server) == {"admin": True, "bob": True}
        assert not errors, errors
    finally:
        context.close()


def test_an_operator_who_is_no_admin_does_not_see_the_section(browser, live_server):
    _create_operator(live_server, "bob", "bobs-password")
    context, page, errors = _logged_in_page(browser, live_server, "admin", live_server.admin_password)
    try:
        page.get_by_role("checkbox", name="bob in population").wait_for(timeout=10000)
        page.get_by_role("button", name="Log out").click()  # and bob logs in on the same page
        page.get_by_label("Operator").fill("bob")
        page.get_by_label("Password").fill("bobs-password")
        page.get_by_role("button", name="Log in").click()
        page.locator("#st-operator", has_text="bob").wait_for(timeout=5000)
        page.locator("#st-connection", has_text="connected").wait_for(timeout=15000)
        assert page.locator("#population").is_hidden()
        assert page.get_by_role("region", name="Population").count() == 0
        assert page.get_by_role("checkbox", name="in population").count() == 0
        assert page.locator("#population-operators li").count() == 0
        assert not errors, errors
    finally:
        context.close()
