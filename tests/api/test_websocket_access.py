"""Who may open the websocket, and how control moves between operators."""

from __future__ import annotations

import time

import httpx
import pytest
from support.console_socket import ConsoleSocket
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

pytestmark = pytest.mark.slow  # real servers


def test_websocket_without_a_session_is_refused(server):
    with pytest.raises(InvalidStatus) as refused:
        connect(server.ws, open_timeout=5)
    assert refused.value.response.status_code == 403


def test_websocket_with_a_bad_token_is_refused(server):
    with pytest.raises(InvalidStatus):
        connect(server.ws, open_timeout=5, additional_headers={"Authorization": "Bearer nope"})


def test_websocket_from_a_foreign_origin_is_refused(server):
    token = server.login()
    with pytest.raises(InvalidStatus) as refused:
        connect(
            server.ws,
            open_timeout=5,
            origin="https://evil.example",
            additional_headers={"Authorization": f"Bearer {token}"},
        )
    assert refused.value.response.status_code == 403


def test_websocket_from_the_services_own_origin_is_accepted(server):
    client = ConsoleSocket(server.ws, token=server.login(), origin=server.http)
    try:
        assert client.state["type"] == "state"
    finally:
        client.close()


def _add_operator(server, name: str, password: str) -> None:
    admin = {"Authorization": f"Bearer {server.login()}"}
    answer = httpx.post(
        server.http + "/api/operators", headers=admin, json={"name": name, "password": password}
    )
    assert answer.status_code == 201


def test_second_operator_observes_then_takes_control_openly(server):
    _add_operator(server, "bob", "bobs-password")
    first = ConsoleSocket(server.ws, token=server.login())
    second = ConsoleSocket(server.ws, token=server.login("bob", "bobs-password"))
    try:
        assert first.wait_for(lambda s: s["controller"])["controller_name"] == "admin"
        watching = second.wait_for(lambda s: s["observers"] == 1)
        assert watching["controller"] is False and watching["operator"] == "admin"
        second.take_control()
        # The loop serves bob from its next tick on.
        taken = second.wait_for(lambda s: s["controller"] and s["operator"] == "bob")
        assert taken["controller_name"] == "bob" and taken["operator"] == "bob"
        deadline = time.monotonic() + 5
        while not first.controls and time.monotonic() < deadline:
            time.sleep(0.02)
        assert first.controls and first.controls[-1]["message"] == "bob took control"
        assert first.wait_for(lambda s: not s["controller"])["controller_name"] == "bob"
        # bob's session starts halted: his console must press the deadman afresh.
        assert taken["mode"] == "halted"
    finally:
        first.close()
        second.close()


def test_second_operator_sees_only_their_own_memories(server):
    _add_operator(server, "bob", "bobs-password")
    admin = {"Authorization": f"Bearer {server.login()}"}
    bob = {"Authorization": f"Bearer {server.login('bob', 'bobs-password')}"}
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        client.set_input(deadman=False)
        client.wait_for(lambda s: s["halt_reason"] == "deadman released")
        client.set_input(deadman=True, zoom=-1.0)
        client.wait_for(lambda s: s["memory"]["revision"] > 0)
        client.set_input(deadman=True)
    finally:
        client.close()
    assert [p["operator"] for p in httpx.get(server.http + "/api/preferences", headers=admin).json()] == [
        "admin"
    ]
    assert httpx.get(server.http + "/api/preferences", headers=bob).json() == []
    assert httpx.get(server.http + "/api/preferences/admin/laser_vibrometer", headers=bob).status_code == 403
