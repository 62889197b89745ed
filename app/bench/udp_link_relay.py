"""A poor Internet link for UDP on loopback, for the benches and the tests: a datagram relay
on 127.0.0.1 that forwards what its clients send to a target, and the target's replies back,
each datagram delayed by a delay with a uniform jitter (so that they may arrive out of
order, as on the Internet) or lost. It does not parse the datagrams, so that a WebRTC
peer's STUN, DTLS and SCTP pass through it untouched: the answerer's SDP is rewritten by
:func:`rewrite_candidates` to offer the relay as its one candidate. The relay runs its own
event loop in a thread of its own, so that synchronous code, or code on another loop, can
use it."""

from __future__ import annotations

import asyncio
import random
import socket

from app.bench.emulator_thread import EmulatorThread

DATAGRAM_BYTES = 65535  # the largest UDP payload
HOST_CANDIDATE_PRIORITY = 2130706431  # RFC 8445's priority of a host candidate of component 1

Address = tuple[str, int]


class UdpLinkRelay(EmulatorThread):
    """Relays the datagrams that clients send to ``127.0.0.1:{port}`` to ``target`` over an
    emulated link, from :meth:`start` until :meth:`stop` (or as a context manager).

    Each client address gets a socket of its own towards the target (connected to it), so
    that the target sees one peer per client, at the relay; the target's replies on it go
    back to that client from the listening socket. Each datagram, either way, is dropped
    with the probability ``loss``, or else delivered ``delay_ms`` ± a uniform random
    ``jitter_ms`` after it came, independently of the others. A datagram that a socket's
    full buffer refuses counts as dropped too.
    """

    thread_name = "udp-link-relay"
    what = "the relay"

    def __init__(
        self,
        target: Address,
        *,
        delay_ms: float = 0.0,
        jitter_ms: float = 0.0,
        loss: float = 0.0,
        seed: int = 0,
    ) -> None:
        if delay_ms < 0 or jitter_ms < 0:
            raise ValueError("delay_ms and jitter_ms must not be negative")
        if not 0 <= loss < 1:
            raise ValueError("loss is a share in [0, 1)")
        super().__init__()
        self.target = target
        self.delay_ms = delay_ms
        self.jitter_ms = jitter_ms
        self.loss = loss
        self.datagrams_to_target = 0  # datagrams delivered from the clients to the target
        self.datagrams_to_client = 0  # datagrams delivered from the target to the clients
        self.dropped_to_target = 0  # datagrams from the clients lost on the way
        self.dropped_to_client = 0  # datagrams from the target lost on the way
        self._random = random.Random(seed)
        self._listener: socket.socket | None = None
        self._upstreams: dict[Address, socket.socket] = {}  # client address → its socket
        self._target_address: Address | None = None  # the target's resolved address
        self._target_family = socket.AF_INET

    @property
    def clients(self) -> list[Address]:
        """The client addresses seen so far, each with its socket towards the target."""
        return list(self._upstreams)

    def _run(self) -> None:
        # A selector loop: its add_reader() watches plain non-blocking sockets (on every OS).
        loop = asyncio.SelectorEventLoop()
        try:
            loop.run_until_complete(self._relay_until_stopped())
            loop.run_until_complete(loop.shutdown_default_executor())  # getaddrinfo's thread
        finally:
            loop.close()

    async def _relay_until_stopped(self) -> None:
        loop = asyncio.get_running_loop()
        stopping = self._begin()
        try:
            family, _, _, _, address = (
                await loop.getaddrinfo(*self.target, type=socket.SOCK_DGRAM, proto=socket.IPPROTO_UDP)
            )[0]
            listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            listener.setblocking(False)
            listener.bind(("127.0.0.1", 0))
        except OSError as error:
            self._listen_failed(error)
            return
        self._target_family, self._target_address = family, (str(address[0]), int(address[1]))
        self._listener = listener
        loop.add_reader(listener.fileno(), self._receive_from_clients)
        self._listening_on(listener.getsockname()[1])
        try:
            await stopping.wait()
        finally:
            for sock in [listener, *self._upstreams.values()]:
                loop.remove_reader(sock.fileno())
                sock.close()

    def _receive_from_clients(self) -> None:
        assert self._listener is not None
        while True:
            try:
                data, client = self._listener.recvfrom(DATAGRAM_BYTES)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionError:  # an ICMP error about an earlier datagram: not this one's
                continue
            except OSError:  # the socket is gone
                return
            upstream = self._upstreams.get(client) or self._open_upstream(client)
            if upstream is not None:
                self._send_later(upstream, data, None, to_target=True)

    def _open_upstream(self, client: Address) -> socket.socket | None:
        """The socket that carries ``client``'s datagrams to the target and its replies."""
        assert self._loop is not None and self._target_address is not None
        upstream = socket.socket(self._target_family, socket.SOCK_DGRAM)
        try:
            upstream.setblocking(False)
            upstream.connect(self._target_address)  # also binds it, to the right interface
        except OSError:
            upstream.close()
            self.dropped_to_target += 1
            return None
        self._upstreams[client] = upstream
        self._loop.add_reader(upstream.fileno(), self._receive_from_target, upstream, client)
        return upstream

    def _receive_from_target(self, upstream: socket.socket, client: Address) -> None:
        assert self._listener is not None
        while True:
            try:
                data = upstream.recv(DATAGRAM_BYTES)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionError:  # the target refused an earlier datagram (ICMP)
                continue
            except OSError:  # the socket is gone
                return
            self._send_later(self._listener, data, client, to_target=False)

    def _send_later(
        self, sock: socket.socket, data: bytes, address: Address | None, *, to_target: bool
    ) -> None:
        """Lose ``data`` or send it after its delay (to ``address``, or on a connected socket)."""
        assert self._loop is not None
        if self._random.random() < self.loss:
            self._count_dropped(to_target)
            return
        self._loop.call_later(self._one_way_delay_s(), self._send, sock, data, address, to_target)

    def _send(self, sock: socket.socket, data: bytes, address: Address | None, to_target: bool) -> None:
        try:
            if address is None:
                sock.send(data)
            else:
                sock.sendto(data, address)
        except OSError:  # a full buffer (as a router's full queue), or a refusal
            self._count_dropped(to_target)
            return
        if to_target:
            self.datagrams_to_target += 1
        else:
            self.datagrams_to_client += 1

    def _count_dropped(self, to_target: bool) -> None:
        if to_target:
            self.dropped_to_target += 1
        else:
            self.dropped_to_client += 1

    def _one_way_delay_s(self) -> float:
        """A datagram's delay [s]: the delay ± a uniform jitter, never negative."""
        return max(0.0, self.delay_ms + self._random.uniform(-self.jitter_ms, self.jitter_ms)) / 1000


def rewrite_candidates(sdp: str, host: str, port: int) -> str:
    """``sdp`` with the relay at ``host:port`` as its one ICE candidate: in each media
    section (and in the session part) that has ``a=candidate:`` lines, the first becomes
    ``a=candidate:1 1 udp 2130706431 {host} {port} typ host`` and the others go; one
    ``a=end-of-candidates`` at most is kept per section; the ``c=`` lines give ``host``.
    Every other line is kept as it is. Only component 1 is offered, which is all that a
    bundled, RTCP-multiplexed session (every WebRTC session) uses."""
    newline = "\r\n" if "\r\n" in sdp else "\n"
    address_type = "IP6" if ":" in host else "IP4"
    candidate = f"a=candidate:1 1 udp {HOST_CANDIDATE_PRIORITY} {host} {port} typ host"
    lines: list[str] = []
    has_candidate = has_end = False  # in the current section
    for line in sdp.split(newline):
        if line.startswith("m="):
            has_candidate = has_end = False
        if line.startswith("a=candidate:"):
            if not has_candidate:
                lines.append(candidate)
                has_candidate = True
        elif line == "a=end-of-candidates":
            if not has_end:
                lines.append(line)
                has_end = True
        elif line.startswith(("c=IN IP4 ", "c=IN IP6 ")):
            lines.append(f"c=IN {address_type} {host}")
        else:
            lines.append(line)
    return newline.join(lines)


def remove_candidates(sdp: str) -> str:
    """``sdp`` without its ``a=candidate:`` and ``a=end-of-candidates`` lines: the offer as
    the answerer must see it for all the traffic to go through the relay. Given the
    offerer's own candidates, the answerer checks them directly, the offerer learns the
    answerer's real address from those checks (a peer-reflexive candidate), and the pair
    that succeeds first, the direct one, is chosen on both sides. Without them, the
    answerer learns the offerer only from the checks that come through the relay (as a
    peer-reflexive candidate at the relay's socket towards it), and answers there. The
    end of the candidates must go too: told that there are none and none to come, an ICE
    agent fails at once (aiortc's answerer even before it makes its answer, which then
    has no candidate), before the first check through the relay could reach it."""
    newline = "\r\n" if "\r\n" in sdp else "\n"
    return newline.join(
        line
        for line in sdp.split(newline)
        if not line.startswith("a=candidate:") and line != "a=end-of-candidates"
    )
