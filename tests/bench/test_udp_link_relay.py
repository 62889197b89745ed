"""The UDP link relay on loopback, against a small echo server: it loses about its share of
the datagrams each way and delivers the others late by the delay, in any order; the replies
go back to the client that sent; and the answerer's SDP is rewritten to offer the relay."""

from __future__ import annotations

import socket
import statistics
import threading
import time
from collections.abc import Iterator

import pytest
from aiortc.sdp import SessionDescription
from support.polling import wait_until

from app.bench.udp_link_relay import UdpLinkRelay, remove_candidates, rewrite_candidates


class UdpEchoServer:
    """Sends every datagram on ``127.0.0.1:{port}`` back where it came from, noting when it
    came and from where."""

    def __init__(self) -> None:
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.bind(("127.0.0.1", 0))
        self.port = self._socket.getsockname()[1]
        self.arrivals: list[tuple[float, bytes, tuple[str, int]]] = []  # [s, monotonic], data, peer
        threading.Thread(target=self._echo, daemon=True).start()

    def _echo(self) -> None:
        while True:
            try:
                data, peer = self._socket.recvfrom(65535)
            except OSError:
                return
            self.arrivals.append((time.monotonic(), data, peer))
            self._socket.sendto(data, peer)

    def close(self) -> None:
        self._socket.close()


class Client:
    """A UDP socket that sends to the relay and notes each reply and when it came."""

    def __init__(self, relay_port: int) -> None:
        self.socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.socket.bind(("127.0.0.1", 0))
        self.socket.connect(("127.0.0.1", relay_port))
        self.replies: list[tuple[float, bytes]] = []  # [s, monotonic], data
        threading.Thread(target=self._receive, daemon=True).start()

    def _receive(self) -> None:
        while True:
            try:
                data = self.socket.recv(65535)
            except OSError:
                return
            self.replies.append((time.monotonic(), data))

    def close(self) -> None:
        self.socket.close()


@pytest.fixture
def echo_server() -> Iterator[UdpEchoServer]:
    server = UdpEchoServer()
    yield server
    server.close()


def test_the_relay_loses_its_share_and_delivers_the_rest_late_by_the_delay(
    echo_server: UdpEchoServer,
) -> None:
    count, burst, loss, delay_ms, jitter_ms = 2000, 10, 0.1, 20.0, 5.0
    with UdpLinkRelay(
        ("127.0.0.1", echo_server.port), delay_ms=delay_ms, jitter_ms=jitter_ms, loss=loss, seed=7
    ) as relay:
        client = Client(relay.port)
        sent_s: list[float] = []
        for number in range(count):
            if number % burst == 0:
                time.sleep(0.005)  # paced: no socket buffer on the way overflows
            sent_s.append(time.monotonic())
            client.socket.send(number.to_bytes(4, "big") + b"joystick" * 8)
        wait_until(lambda: relay.datagrams_to_target + relay.dropped_to_target == count, timeout=2.0)
        wait_until(
            lambda: relay.datagrams_to_client + relay.dropped_to_client == relay.datagrams_to_target,
            timeout=2.0,
        )
        wait_until(lambda: len(client.replies) == relay.datagrams_to_client, timeout=2.0)
        client.close()

    # Each way, the count lost is binomial (count, loss): 6 standard deviations either side.
    for sent, dropped in [
        (count, relay.dropped_to_target),
        (relay.datagrams_to_target, relay.dropped_to_client),
    ]:
        tolerance = 6 * (sent * loss * (1 - loss)) ** 0.5
        assert abs(dropped - sent * loss) < tolerance
    assert len(echo_server.arrivals) == relay.datagrams_to_target  # the rest, all delivered

    numbers = [int.from_bytes(data[:4], "big") for _, data, _ in echo_server.arrivals]
    assert numbers != sorted(numbers)  # delayed independently: some overtook others
    arrived_s = {number: at for (at, _, _), number in zip(echo_server.arrivals, numbers, strict=True)}
    to_server_s = [arrived_s[number] - sent_s[number] for number in numbers]
    to_client_s = [at - arrived_s[int.from_bytes(data[:4], "big")] for at, data in client.replies]
    least_s = (delay_ms - jitter_ms) / 1000 - 0.001  # the event loop's timer resolution
    assert min(to_server_s) >= least_s
    assert min(to_client_s) >= least_s
    most_s = (delay_ms + jitter_ms) / 1000 + 0.05  # a loaded machine's scheduling
    assert statistics.median(to_server_s) < most_s
    assert statistics.median(to_client_s) < most_s


def test_the_replies_go_back_to_the_client_that_sent(echo_server: UdpEchoServer) -> None:
    with UdpLinkRelay(("127.0.0.1", echo_server.port), delay_ms=5.0, jitter_ms=2.0) as relay:
        clients = {name: Client(relay.port) for name in ("left", "right")}
        for number in range(20):
            for name, client in clients.items():
                client.socket.send(f"{name} {number}".encode())
        wait_until(lambda: all(len(client.replies) == 20 for client in clients.values()), timeout=2.0)
        addresses = {client.socket.getsockname() for client in clients.values()}
        assert set(relay.clients) == addresses
        for client in clients.values():
            client.close()

    for name, client in clients.items():
        assert sorted(data for _, data in client.replies) == sorted(f"{name} {n}".encode() for n in range(20))
    # The target sees the relay, one socket per client, not the clients.
    peers = {peer for _, _, peer in echo_server.arrivals}
    assert len(peers) == 2
    assert not peers & addresses


ANSWER = "\r\n".join(
    [
        "v=0",
        "o=- 4007067115 4007067115 IN IP4 0.0.0.0",
        "s=-",
        "t=0 0",
        "a=group:BUNDLE 0",
        "a=msid-semantic:WMS *",
        "m=application 34537 UDP/DTLS/SCTP webrtc-datachannel",
        "c=IN IP4 192.0.2.2",
        "a=mid:0",
        "a=sctp-port:5000",
        "a=max-message-size:262144",
        "a=candidate:f957a2332b1715da3b0ef8ba684454eb 1 udp 2130706431 192.0.2.2 34537 typ host",
        "a=candidate:d0bcf3d9c29a2bc887618212a1623bfa 1 udp 2130706431 fd00::2 57657 typ host",
        "a=candidate:a1b2c3d4 1 udp 1694498815 203.0.113.7 40001 typ srflx raddr 192.0.2.2 rport 34537",
        "a=end-of-candidates",
        "a=end-of-candidates",
        "a=ice-ufrag:nTfb",
        "a=ice-pwd:MUqueCcgt0ugvhEYm5oVlJ",
        "a=fingerprint:sha-256 D8:12:30:6B:17:89:07:B2:51:4C:5E:B6:0D:C0:7A:96:2D:0D:B3:5F:9F:77:56:5C"
        ":A9:5E:0A:0D:3B:64:BB:E5",
        "a=setup:active",
        "",
    ]
)  # an aiortc answer, with a server reflexive candidate and a repeated end added


def test_rewrite_candidates_offers_the_relay_as_the_one_candidate() -> None:
    rewritten = rewrite_candidates(ANSWER, "127.0.0.1", 50903)

    lines = rewritten.split("\r\n")
    assert [line for line in lines if line.startswith("a=candidate:")] == [
        "a=candidate:1 1 udp 2130706431 127.0.0.1 50903 typ host"
    ]
    assert lines.count("a=end-of-candidates") == 1
    assert [line for line in lines if line.startswith("c=")] == ["c=IN IP4 127.0.0.1"]
    kept = [line for line in ANSWER.split("\r\n") if not line.startswith(("a=candidate:", "a=end-of", "c="))]
    assert [line for line in lines if not line.startswith(("a=candidate:", "a=end-of", "c="))] == kept
    media = SessionDescription.parse(rewritten).media[0]  # still a valid SDP for aiortc
    assert [(c.ip, c.port, c.type, c.component) for c in media.ice_candidates] == [
        ("127.0.0.1", 50903, "host", 1)
    ]
    assert media.ice_candidates_complete


def test_remove_candidates_keeps_all_but_the_candidates() -> None:
    removed = remove_candidates(ANSWER)

    assert "a=candidate:" not in removed
    assert "a=end-of-candidates" not in removed
    assert removed.split("\r\n") == [
        line for line in ANSWER.split("\r\n") if not line.startswith(("a=candidate:", "a=end-of"))
    ]
