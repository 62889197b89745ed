"""Many consoles on one service: one state stream encoded once per period, observers at
their own lower rate, a per-account cap on open sockets, and a client that stops reading
dropped instead of buffered."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Iterator

import httpx
import pytest
from support.console_socket import ConsoleSocket
from support.served_app import ServerProcess, start_server

from app.api import websocket
from app.api.connections import OUTBOX_MESSAGES, Connection

pytestmark = pytest.mark.slow  # real servers

CAP = 3


@pytest.fixture(scope="module")
def capped_server(tmp_path_factory) -> Iterator[ServerProcess]:
    """A service whose accounts may hold ``CAP`` console sockets each."""
    running = start_server(tmp_path_factory.mktemp("fanout") / "data", LCP_MAX_SOCKETS_PER_OPERATOR=str(CAP))
    yield running
    running.stop()


def _wait_closed(client: ConsoleSocket, timeout: float = 5.0) -> tuple[int, str]:
    deadline = time.monotonic() + timeout
    while client.closed is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert client.closed is not None, "the connection is still open"
    return client.closed


def test_an_account_holds_at_most_its_cap_of_console_sockets(capped_server: ServerProcess) -> None:
    token = capped_server.login()
    consoles = [ConsoleSocket(capped_server.ws, token=token, stream=False) for _ in range(CAP)]
    try:
        for console in consoles:
            console.wait_for(lambda s: True)
        extra = ConsoleSocket(capped_server.ws, token=token, stream=False)
        code, reason = _wait_closed(extra)
        assert code == websocket.TOO_MANY_CONNECTIONS
        assert f"has {CAP} console connections open" in reason
        assert not extra.states  # refused before any state was sent
        # A second session of the same account counts against the same cap.
        again = ConsoleSocket(capped_server.ws, token=capped_server.login(), stream=False)
        assert _wait_closed(again)[0] == websocket.TOO_MANY_CONNECTIONS
        # The refused ones cost the open ones nothing.
        for console in consoles:
            console.wait_for(lambda s: True)
            assert console.closed is None
        # Closing one frees a place.
        consoles.pop().close()
        time.sleep(0.3)
        consoles.append(ConsoleSocket(capped_server.ws, token=token, stream=False))
        consoles[-1].wait_for(lambda s: True)
        assert consoles[-1].closed is None
    finally:
        for console in consoles:
            console.close()


def test_other_accounts_are_not_held_by_one_accounts_cap(capped_server: ServerProcess) -> None:
    admin = capped_server.login()
    created = httpx.post(
        capped_server.http + "/api/operators",
        json={"name": "viewer", "password": "viewer-password-1", "role": "operator"},
        headers={"Authorization": f"Bearer {admin}"},
    )
    assert created.status_code == 201
    full = [ConsoleSocket(capped_server.ws, token=admin, stream=False) for _ in range(CAP)]
    try:
        other = ConsoleSocket(
            capped_server.ws, token=capped_server.login("viewer", "viewer-password-1"), stream=False
        )
        assert other.wait_for(lambda s: True)["controller"] is False
        other.close()
    finally:
        for console in full:
            console.close()


def test_observers_get_the_lower_observer_rate_and_the_controller_the_full_one(tmp_path) -> None:
    server = start_server(tmp_path / "data", LCP_STATE_RATE_HZ="50", LCP_OBSERVER_STATE_RATE_HZ="10")
    try:
        token = server.login()
        controller = ConsoleSocket(server.ws, token=token, stream=False)
        controller.wait_for(lambda s: s["controller"])
        observer = ConsoleSocket(server.ws, token=token, stream=False)
        observer.wait_for(lambda s: True)
        first_controller, first_observer = len(controller.states), len(observer.states)
        time.sleep(3.0)
        got_controller = len(controller.states) - first_controller
        got_observer = len(observer.states) - first_observer
        # Ratios, not rates: a loaded machine slows both streams alike.
        assert got_observer > 0 and 3 <= got_controller / got_observer <= 8, (got_controller, got_observer)
        # Both see the same state: the observer's says it observes, the controller's that it controls.
        assert controller.states[-1]["controller"] is True and observer.states[-1]["controller"] is False
        assert observer.states[-1]["controller_name"] == "admin" and observer.states[-1]["observers"] == 1
        controller.close()
        observer.close()
    finally:
        server.stop()


class _StuckSocket:
    """A websocket whose client stopped reading: a send never completes until released."""

    def __init__(self) -> None:
        self.sent: list[str] = []
        self.release = asyncio.Event()

    async def send_text(self, text: str) -> None:
        await self.release.wait()
        self.sent.append(text)


def test_a_client_that_stops_reading_is_dropped_not_buffered(monkeypatch) -> None:
    monkeypatch.setattr(websocket, "SEND_TIMEOUT_S", 0.2)

    async def scenario() -> None:
        stuck = _StuckSocket()
        connection = Connection("ada", "operator")
        connection.offer_state("state 0")
        writer = asyncio.create_task(websocket._write(stuck, connection))  # type: ignore[arg-type]  # a fake socket
        for i in range(1, 1000):  # the stream goes on while the send hangs
            connection.offer_state(f"state {i}")
            connection.send_later(f"ack {i}")
        with pytest.raises(TimeoutError):
            await asyncio.wait_for(writer, 2.0)
        # What waits is bounded: the newest state only, and the newest acks.
        assert connection.state_text == "state 999"
        assert len(connection.outbox) <= OUTBOX_MESSAGES and connection.outbox[-1] == "ack 999"

    asyncio.run(scenario())


def test_a_writer_that_lags_sends_its_acks_in_order_then_only_the_newest_state() -> None:
    async def scenario() -> None:
        slow = _StuckSocket()
        connection = Connection("ada", "operator")
        connection.offer_state("state 0")
        writer = asyncio.create_task(websocket._write(slow, connection))  # type: ignore[arg-type]  # a fake socket
        await asyncio.sleep(0.05)  # the writer is in its first send
        for i in range(1, 50):
            connection.offer_state(f"state {i}")
        connection.send_later("ack 1")
        connection.send_later("ack 2")
        slow.release.set()
        await asyncio.sleep(0.1)
        writer.cancel()
        assert slow.sent == ["state 0", "ack 1", "ack 2", "state 49"]

    asyncio.run(scenario())
