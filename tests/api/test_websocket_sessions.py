"""A console connection lives only as long as its session: a logout (here or on another
service that shares the database), an expiry or the removal of the operator closes it
within a second with 1008, and the robots halt if it was in control."""

from __future__ import annotations

import time
from collections.abc import Iterator

import httpx
import pytest
from support.console_socket import ConsoleSocket
from support.operator_moves import arm
from support.served_app import ServerProcess, start_server

from app.store.database import make_engine
from app.store.repository import Repository

pytestmark = pytest.mark.slow  # real servers

CLOSE_WITHIN = 1.0  # [s] the promise: an ended session's console is gone within a second


@pytest.fixture(scope="module")
def shared_server(tmp_path_factory) -> Iterator[ServerProcess]:
    """One service for the tests that each use sessions of their own."""
    running = start_server(tmp_path_factory.mktemp("sessions") / "data")
    yield running
    running.stop()


def _auth(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def _jogging(server: ServerProcess, token: str) -> ConsoleSocket:
    """A console of ``token``'s operator in control, moving the GR along y."""
    client = ConsoleSocket(server.ws, token=token)
    client.wait_for(lambda s: s["controller"])
    arm(client)
    client.set_input(deadman=True, y=1.0)
    client.wait_for(lambda s: s["mode"] == "running")
    return client


def _closed_within(client: ConsoleSocket, since: float, limit: float) -> float:
    """Seconds from ``since`` until the server closed ``client`` (fails after ``limit`` + 2 s)."""
    deadline = since + limit + 2.0
    while client.closed is None and time.monotonic() < deadline:
        time.sleep(0.005)
    assert client.closed is not None, "the connection is still open"
    return time.monotonic() - since


def _assert_halted_and_still(server: ServerProcess) -> None:
    """The loop has no controller any more and the GR stands still."""
    watcher = _auth(server.login())
    state = httpx.get(server.http + "/api/state", headers=watcher).json()
    assert state["mode"] == "halted" and state["halt_reason"] == "no controlling connection", state
    time.sleep(0.3)  # the halt ramp is over
    before = httpx.get(server.http + "/api/state", headers=watcher).json()["gr"]["q"]
    time.sleep(0.4)
    after = httpx.get(server.http + "/api/state", headers=watcher).json()["gr"]["q"]
    assert after == pytest.approx(before, abs=1e-9), "the GR moved after the session ended"


def test_logout_closes_the_console_at_once_and_halts(shared_server):
    token = shared_server.login()
    client = _jogging(shared_server, token)
    try:
        acks_before = len(client.acks)
        logged_out = time.monotonic()
        assert httpx.post(shared_server.http + "/api/logout", headers=_auth(token)).status_code == 204
        elapsed = _closed_within(client, logged_out, CLOSE_WITHIN)
        assert client.closed[0] == 1008 and "session" in client.closed[1]
        assert elapsed < CLOSE_WITHIN, f"closed {elapsed:.3f} s after the logout"
        assert len(client.acks) - acks_before < 60, "input went on being applied"
        _assert_halted_and_still(shared_server)
    finally:
        client.close()


def test_a_session_ended_in_the_shared_database_closes_the_console(shared_server):
    """What another service on the same database does at a logout: delete the session."""
    token = shared_server.login()
    client = _jogging(shared_server, token)
    url = f"sqlite:///{(shared_server.log_path.parent / 'learning-camera.sqlite3').resolve()}"
    other_service = Repository(make_engine(url))
    try:
        ended = time.monotonic()
        other_service.end_session(token)
        elapsed = _closed_within(client, ended, CLOSE_WITHIN)
        assert client.closed[0] == 1008
        assert elapsed < CLOSE_WITHIN, f"closed {elapsed:.3f} s after the logout elsewhere"
        _assert_halted_and_still(shared_server)
    finally:
        client.close()
        other_service.engine.dispose()


def test_removing_the_operator_closes_their_console(shared_server, monkeypatch):
    from app.cli import main

    admin = _auth(shared_server.login())
    created = httpx.post(
        shared_server.http + "/api/operators",
        headers=admin,
        json={"name": "carol", "password": "carols-password"},
    )
    assert created.status_code == 201
    client = _jogging(shared_server, shared_server.login("carol", "carols-password"))
    try:
        assert client.state["controller_name"] == "carol"
        monkeypatch.setenv("LCP_DATA_DIR", str(shared_server.log_path.parent))
        removed = time.monotonic()
        assert main(["operators", "remove", "carol"]) == 0
        elapsed = _closed_within(client, removed, CLOSE_WITHIN)
        assert client.closed[0] == 1008
        assert elapsed < CLOSE_WITHIN, f"closed {elapsed:.3f} s after the removal"
        _assert_halted_and_still(shared_server)
    finally:
        client.close()


def test_logout_of_an_observer_leaves_the_controller_driving(shared_server):
    driver = _jogging(shared_server, shared_server.login())
    observer_token = shared_server.login()
    observer = ConsoleSocket(shared_server.ws, token=observer_token)
    try:
        observer.wait_for(lambda s: not s["controller"])
        assert (
            httpx.post(shared_server.http + "/api/logout", headers=_auth(observer_token)).status_code == 204
        )
        _closed_within(observer, time.monotonic(), CLOSE_WITHIN)
        assert observer.closed[0] == 1008
        assert driver.closed is None
        assert driver.wait_for(lambda s: s["mode"] == "running")["controller"] is True
    finally:
        driver.close()
        observer.close()


@pytest.mark.slow
def test_an_expired_session_closes_the_console(tmp_path):
    lifetime = 2.5  # [s]
    server = start_server(tmp_path / "data", LCP_SESSION_HOURS=str(lifetime / 3600))
    try:
        logged_in = time.monotonic()
        client = _jogging(server, server.login())
        try:
            elapsed = _closed_within(client, logged_in, lifetime + CLOSE_WITHIN)
            assert client.closed[0] == 1008
            assert lifetime - 0.2 < elapsed < lifetime + CLOSE_WITHIN, f"closed after {elapsed:.2f} s"
            _assert_halted_and_still(server)
        finally:
            client.close()
    finally:
        server.stop()
