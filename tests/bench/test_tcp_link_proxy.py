"""The TCP link proxy on loopback, against a small echo server: the bytes pass intact and in
order, late by the delay each way; a hold stalls both directions for its length, then all
that was held comes, nothing lost; a close passes through; so does a websocket."""

from __future__ import annotations

import itertools
import os
import socket
import statistics
import threading
import time
from collections.abc import Iterator

import pytest
from support.polling import wait_until
from websockets.sync.client import connect as websocket_connect
from websockets.sync.server import ServerConnection
from websockets.sync.server import serve as websocket_serve

from app.bench.tcp_link_proxy import TcpLinkProxy

MESSAGE_BYTES = 32


class EchoServer:
    """Echoes every connection on ``127.0.0.1:{port}``, noting when each byte count came."""

    def __init__(self) -> None:
        self._listener = socket.create_server(("127.0.0.1", 0))
        self.port = self._listener.getsockname()[1]
        self.arrivals: list[tuple[float, int]] = []  # [s, monotonic], bytes received so far
        self.closed_by_peer = threading.Event()
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                connection, _ = self._listener.accept()
            except OSError:
                return
            threading.Thread(target=self._echo, args=(connection,), daemon=True).start()

    def _echo(self, connection: socket.socket) -> None:
        connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        received = 0
        with connection:
            while data := connection.recv(65536):
                received += len(data)
                self.arrivals.append((time.monotonic(), received))
                connection.sendall(data)
        self.closed_by_peer.set()

    def arrival_s(self, byte_count: int) -> float:
        """When the server had received more than ``byte_count`` bytes [s, monotonic]."""
        return next(at for at, received in self.arrivals if received > byte_count)

    def close(self) -> None:
        self._listener.close()


@pytest.fixture
def echo_server() -> Iterator[EchoServer]:
    server = EchoServer()
    yield server
    server.close()


def _connect(port: int) -> socket.socket:
    client = socket.create_connection(("127.0.0.1", port), timeout=5.0)
    client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return client


def _receive_exactly(client: socket.socket, size: int) -> bytes:
    data = bytearray()
    while len(data) < size:
        chunk = client.recv(size - len(data))
        assert chunk, "the proxy closed the connection early"
        data += chunk
    return bytes(data)


def test_bytes_pass_intact_and_in_order_late_by_the_delay_each_way(echo_server: EchoServer) -> None:
    delay_ms, jitter_ms = 40.0, 10.0
    with TcpLinkProxy(
        ("127.0.0.1", echo_server.port), delay_ms=delay_ms, jitter_ms=jitter_ms, seed=1
    ) as proxy:
        client = _connect(proxy.port)
        to_server_s, to_client_s = [], []
        for number in range(10):  # one at a time: each message alone on the link
            message = number.to_bytes(4, "big") + os.urandom(MESSAGE_BYTES - 4)
            sent_s = time.monotonic()
            client.sendall(message)
            assert _receive_exactly(client, MESSAGE_BYTES) == message
            received_s = time.monotonic()
            arrived_s = echo_server.arrival_s(number * MESSAGE_BYTES)
            to_server_s.append(arrived_s - sent_s)
            to_client_s.append(received_s - arrived_s)

        bulk = os.urandom(1 << 20)  # many chunks, each with its own jitter: still in order
        sender = threading.Thread(target=client.sendall, args=(bulk,))
        sender.start()
        echoed = _receive_exactly(client, len(bulk))
        sender.join()
        client.close()

        assert echoed == bulk
        least_s = (delay_ms - jitter_ms) / 1000 - 0.001  # the event loop's timer resolution
        assert min(to_server_s) >= least_s
        assert min(to_client_s) >= least_s
        most_s = (delay_ms + jitter_ms) / 1000 + 0.05  # a loaded machine's scheduling
        assert statistics.median(to_server_s) < most_s
        assert statistics.median(to_client_s) < most_s
        total_bytes = 10 * MESSAGE_BYTES + len(bulk)
        wait_until(lambda: proxy.bytes_to_target == proxy.bytes_to_client == total_bytes, timeout=2.0)
        assert proxy.connections == 1


def test_a_hold_stalls_both_ways_for_its_length_then_delivers_all_in_order(echo_server: EchoServer) -> None:
    hold_ms, period_s, count = 250.0, 0.02, 40  # the hold begins 0.5 s after the start
    with TcpLinkProxy(
        ("127.0.0.1", echo_server.port), delay_ms=5.0, hold_every_s=0.5, hold_ms=hold_ms
    ) as proxy:
        client = _connect(proxy.port)
        messages = [number.to_bytes(4, "big") + os.urandom(MESSAGE_BYTES - 4) for number in range(count)]

        def send() -> None:
            start_s = time.monotonic()
            for number, message in enumerate(messages):
                time.sleep(max(0.0, start_s + number * period_s - time.monotonic()))
                client.sendall(message)

        sender = threading.Thread(target=send)
        sender.start()
        echoed_s, echoed = [], []
        for _ in messages:
            echoed.append(_receive_exactly(client, MESSAGE_BYTES))
            echoed_s.append(time.monotonic())
        sender.join()
        client.close()
        holds = proxy.holds

    assert echoed == messages  # nothing lost, nothing out of order
    assert holds >= 1
    gaps_s = sorted(later - earlier for earlier, later in itertools.pairwise(echoed_s))
    # The echoes stop for the hold, plus at most a sending period; the other gaps are periods.
    assert hold_ms / 1000 - period_s <= gaps_s[-1] <= hold_ms / 1000 + period_s + 0.1
    assert gaps_s[-2] < hold_ms / 2000


def test_a_close_of_either_side_closes_the_other(echo_server: EchoServer) -> None:
    with TcpLinkProxy(("127.0.0.1", echo_server.port), delay_ms=10.0) as proxy:
        client = _connect(proxy.port)
        client.sendall(b"bye")
        assert _receive_exactly(client, 3) == b"bye"
        client.close()
        assert echo_server.closed_by_peer.wait(2.0)

    with socket.create_server(("127.0.0.1", 0)) as closing_server:

        def greet_and_close() -> None:
            connection, _ = closing_server.accept()
            with connection:
                connection.sendall(b"hello")

        threading.Thread(target=greet_and_close, daemon=True).start()
        with TcpLinkProxy(("127.0.0.1", closing_server.getsockname()[1]), delay_ms=10.0) as proxy:
            client = _connect(proxy.port)
            assert _receive_exactly(client, 5) == b"hello"
            assert client.recv(1) == b""  # the end came after the data
            client.close()


def test_stop_closes_the_open_connections(echo_server: EchoServer) -> None:
    proxy = TcpLinkProxy(("127.0.0.1", echo_server.port), delay_ms=10.0, hold_every_s=0.05, hold_ms=10.0)
    proxy.start()
    client = _connect(proxy.port)
    client.sendall(b"ping")
    assert _receive_exactly(client, 4) == b"ping"
    proxy.stop()
    assert client.recv(1) == b""
    client.close()
    assert echo_server.closed_by_peer.wait(2.0)


def test_a_websocket_passes_through_untouched() -> None:
    def echo(connection: ServerConnection) -> None:
        for message in connection:
            connection.send(message)

    with websocket_serve(echo, "127.0.0.1", 0) as server:
        threading.Thread(target=server.serve_forever, daemon=True).start()
        server_port = server.socket.getsockname()[1]
        with TcpLinkProxy(("127.0.0.1", server_port), delay_ms=10.0, jitter_ms=5.0) as proxy:
            with websocket_connect(f"ws://127.0.0.1:{proxy.port}/joystick", open_timeout=5.0) as websocket:
                for number in range(5):
                    websocket.send(f'{{"axis": {number}}}')
                    assert websocket.recv(timeout=2.0) == f'{{"axis": {number}}}'
            assert proxy.bytes_to_target > 0 and proxy.bytes_to_client > 0
        server.shutdown()
