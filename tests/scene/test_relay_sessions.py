"""The relay against the real service: tickets, the session checked while a websocket is
open (a logout closes it within a second), and what a browser may send through it."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from support.polling import wait_until
from support.scene_helpers import ViserTestClient
from support.served_app import ServerProcess, start_server

from app.api.scene_relay import MAX_BROWSER_MESSAGE_BYTES

pytestmark = pytest.mark.slow  # a real server


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    running = start_server(
        Path(tmp_path_factory.mktemp("relay-sessions")) / "data", LCP_CONTROL_PROCESS="false"
    )
    yield running
    running.stop()


def _ticket(server: ServerProcess, token: str) -> dict:
    answer = httpx.post(server.http + "/scene/tickets", headers={"Authorization": f"Bearer {token}"})
    answer.raise_for_status()
    return answer.json()


def test_a_ticket_needs_a_session(server: ServerProcess) -> None:
    assert httpx.post(server.http + "/scene/tickets").status_code == 401
    assert httpx.get(server.http + "/scene/t/not-a-ticket/").status_code == 401


def test_the_ticket_page_is_viser_with_the_console_frame_script(server: ServerProcess) -> None:
    urls = _ticket(server, server.login())
    for path in (urls["cell"], urls["camera"]):
        page = httpx.get(server.http + path, headers={"Accept-Encoding": "gzip"})
        assert page.status_code == 200
        assert page.headers["referrer-policy"] == "no-referrer"
        head = page.text[: page.text.lower().index("</head>")]
        assert '<script src="/static/scene-frame.js"></script>' in head
    assert httpx.get(server.http + "/static/scene-frame.js").status_code == 200


@pytest.mark.parametrize("how", ["ticket", "cookie"])
def test_logout_closes_the_relay_websocket_within_a_second(server: ServerProcess, how: str) -> None:
    token = server.login()
    page = _ticket(server, token)["cell"]
    if how == "ticket":
        client = ViserTestClient(server.ws.removesuffix("/ws") + page.rstrip("/"))
    else:
        client = ViserTestClient(
            server.ws.removesuffix("/ws") + "/scene", {"Authorization": f"Bearer {token}"}
        )
    try:
        wait_until(lambda: client.received > 0)  # the scene streams
        assert (
            httpx.post(server.http + "/api/logout", headers={"Authorization": f"Bearer {token}"}).status_code
            < 300
        )
        logged_out = time.monotonic()
        wait_until(lambda: client.closed is not None, timeout=5)
        closed_after = time.monotonic() - logged_out
        assert client.closed[0] == 1008
        assert closed_after <= 1.0, f"closed {closed_after:.2f} s after the logout"
    finally:
        client.close()
    if how == "ticket":  # the ended session's ticket opens nothing any more
        assert httpx.get(server.http + page).status_code == 401


def test_a_browser_frame_over_the_limit_closes_the_relay_with_1009(server: ServerProcess) -> None:
    client = ViserTestClient(
        server.ws.removesuffix("/ws") + _ticket(server, server.login())["cell"].rstrip("/")
    )
    try:
        wait_until(lambda: client.received > 0)
        client.send(b"\x00" * (MAX_BROWSER_MESSAGE_BYTES + 1))
        wait_until(lambda: client.closed is not None, timeout=5)
        assert client.closed[0] == 1009
    finally:
        client.close()
