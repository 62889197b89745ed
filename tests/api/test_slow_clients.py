"""Slow HTTP clients (slowloris): a request whose headers do not arrive within
``LCP_HEADER_TIMEOUT_S`` gets 408 and its connection is closed; requests, kept-alive
connections and websockets of ordinary clients are not affected."""

from __future__ import annotations

import contextlib
import socket
import time
from collections.abc import Iterator

import httpx
import pytest
from support.console_socket import ConsoleSocket
from support.served_app import ServerProcess, start_server

pytestmark = pytest.mark.slow  # real servers, driven for seconds

HEADER_TIMEOUT_S = 1.0


@pytest.fixture(scope="module")
def server(tmp_path_factory) -> Iterator[ServerProcess]:
    """A service that gives request headers ``HEADER_TIMEOUT_S``."""
    running = start_server(
        tmp_path_factory.mktemp("slow") / "data", LCP_HEADER_TIMEOUT_S=str(HEADER_TIMEOUT_S)
    )
    yield running
    running.stop()


def _connect(server: ServerProcess) -> socket.socket:
    raw = socket.create_connection(("127.0.0.1", server.port), timeout=10)
    raw.settimeout(10)
    return raw


def _read_all(raw: socket.socket) -> bytes:
    """Everything the server sends until it closes the connection."""
    received = b""
    while chunk := raw.recv(4096):
        received += chunk
    return received


def test_headers_dripped_byte_by_byte_are_cut_off_with_408(server: ServerProcess) -> None:
    raw = _connect(server)
    raw.sendall(b"GET /api/health HTTP/1.1\r\nHost: x\r\n")
    started = time.monotonic()
    raw.settimeout(0.2)
    closed_at = None
    for _ in range(int(10 * HEADER_TIMEOUT_S / 0.2)):  # a header byte every 0.2 s
        try:
            raw.sendall(b"X")
            answer = raw.recv(4096)
        except TimeoutError:
            continue
        except OSError:
            closed_at = time.monotonic()
            break
        closed_at = time.monotonic()
        assert answer.startswith(b"HTTP/1.1 408 "), answer
        break
    raw.close()
    assert closed_at is not None, "the dripping client was never cut off"
    assert closed_at - started < HEADER_TIMEOUT_S + 2.0


def test_a_connection_that_never_sends_a_byte_is_closed(server: ServerProcess) -> None:
    raw = _connect(server)
    started = time.monotonic()
    answer = _read_all(raw)
    raw.close()
    assert answer.startswith(b"HTTP/1.1 408 ")
    assert time.monotonic() - started < HEADER_TIMEOUT_S + 2.0


def test_ordinary_requests_and_kept_alive_connections_work(server: ServerProcess) -> None:
    with httpx.Client(base_url=server.http, timeout=10) as client:
        for _ in range(4):  # one connection, pauses shorter than the deadline between requests
            assert client.get("/api/health").status_code == 200
            time.sleep(HEADER_TIMEOUT_S / 2)
    raw = _connect(server)  # headers in two parts, well within the deadline
    raw.sendall(b"GET /api/health HTTP/1.1\r\n")
    time.sleep(HEADER_TIMEOUT_S / 3)
    raw.sendall(b"Host: x\r\nConnection: close\r\n\r\n")
    answer = _read_all(raw)
    raw.close()
    assert answer.startswith(b"HTTP/1.1 200 ")


def test_a_console_websocket_outlives_the_header_deadline(server: ServerProcess) -> None:
    console = ConsoleSocket(server.ws, token=server.login(), stream=True)
    try:
        console.wait_for(lambda s: True)
        time.sleep(3 * HEADER_TIMEOUT_S)
        count = len(console.states)
        console.wait_for(lambda s: True)
        assert console.closed is None and len(console.states) > count
    finally:
        console.close()


def test_the_estop_is_answered_while_many_clients_drip_headers(server: ServerProcess) -> None:
    token = server.login()
    dripping = [_connect(server) for _ in range(100)]
    try:
        for raw in dripping:
            raw.sendall(b"POST /api/estop HTTP/1.1\r\nHost: x\r\n")
        answer = httpx.post(
            server.http + "/api/estop", headers={"Authorization": f"Bearer {token}"}, timeout=10
        )
        assert answer.status_code == 200 and answer.json()["mode"] == "estop"
        time.sleep(HEADER_TIMEOUT_S + 1.0)
        cut_off = 0
        for raw in dripping:
            raw.settimeout(2.0)
            with contextlib.suppress(OSError):  # a reset counts as not cut off cleanly
                cut_off += _read_all(raw).startswith(b"HTTP/1.1 408 ")
        assert cut_off == len(dripping)
    finally:
        for raw in dripping:
            raw.close()
        httpx.post(server.http + "/api/estop/reset", headers={"Authorization": f"Bearer {token}"}, timeout=10)
