"""A console that drives the real service over an emulated line, as the benches and the
tests of the input link do (``bench link``, ``tests/api/test_input_link.py``).

Its websocket goes through a :class:`~app.bench.tcp_link_proxy.TcpLinkProxy` (delay,
jitter, and the holds of TCP retransmitting a lost segment), and, with ``channel``, its
WebRTC peer's unordered ``input`` data channel goes through a
:class:`~app.bench.udp_link_relay.UdpLinkRelay` (delay, jitter, datagram loss): the offer
goes without its candidates and the answer's are pointed at the relay, so that ICE finds
the service only through it. Input is sent at 50 Hz by both paths, as the browser console
sends it (static/link.js), and the state is read from the websocket.
"""

from __future__ import annotations

import asyncio
import contextlib
import ipaddress
import json
import math
import time
from dataclasses import dataclass, field
from typing import Any

import httpx
from websockets.asyncio.client import ClientConnection, connect

from app.bench.tcp_link_proxy import TcpLinkProxy
from app.bench.udp_link_relay import UdpLinkRelay, remove_candidates, rewrite_candidates

SEND_PERIOD_S = 0.02  # [s] 50 Hz, as the browser console
OPEN_TIMEOUT_S = 20.0  # [s] the channel open and bound (a handshake datagram lost costs ~1 s)
REARM_RELEASE_S = 0.1  # [s] the deadman let go for this long to re-arm


@dataclass(frozen=True)
class Line:
    """An emulated line between the console and the service."""

    name: str
    delay_ms: float = 0.0  # [ms] one way, each direction
    jitter_ms: float = 0.0  # [ms] ± uniform, per chunk or datagram
    hold_every_s: float | None = None  # [s] the websocket's stream held this often (None: never)
    hold_ms: float = 0.0  # [ms] for this long
    loss: float = 0.0  # share of the data channel's datagrams lost, each direction
    channel: bool = True  # input on the WebRTC data channel too (False: the websocket only)
    seed: int = 1

    def as_json(self) -> dict[str, Any]:
        """The line's figures, as ``bench link --json`` names them."""
        return {
            "link": self.name,
            "delay_ms": self.delay_ms,
            "jitter_ms": self.jitter_ms,
            "hold_every_s": self.hold_every_s,
            "hold_ms": self.hold_ms,
            "loss": self.loss,
            "channel": self.channel,
        }


@dataclass
class Drive:
    """What a drive over a line showed."""

    seconds: float = 0.0
    holds: int = 0  # the state's hold count, end minus start
    halts: int = 0  # motion stopped by anything but the operator (holds not counted)
    rearms: int = 0  # times the console had to release and press the deadman
    input_age_ms: list[float] = field(default_factory=list)  # the state's, while driving
    travelled_m: float = 0.0  # the GR tool's path length, from the states
    halt_reasons: list[str] = field(default_factory=list)

    def percentile(self, share: float) -> float:
        """The input age at ``share`` (0..1) [ms]; NaN without samples."""
        ages = sorted(self.input_age_ms)
        if not ages:
            return math.nan
        return ages[min(len(ages) - 1, int(share * len(ages)))]


def _first_ipv4_udp_candidate(sdp: str) -> tuple[str, int]:
    """The host and port of the SDP's first IPv4 UDP ICE candidate."""
    for line in sdp.splitlines():
        if line.startswith("a=candidate:"):
            parts = line.split()
            if parts[2].lower() == "udp":
                with contextlib.suppress(ValueError):
                    if ipaddress.ip_address(parts[4]).version == 4:
                        return parts[4], int(parts[5])
    raise RuntimeError("the service's answer has no IPv4 UDP candidate")


class LinkConsole:
    """One console of ``token``'s session on the service at ``http_base``, over ``line``."""

    def __init__(self, http_base: str, port: int, token: str, line: Line) -> None:
        self.http_base = http_base
        self.port = port
        self.token = token
        self.line = line
        self.proxy = TcpLinkProxy(
            ("127.0.0.1", port),
            delay_ms=line.delay_ms,
            jitter_ms=line.jitter_ms,
            hold_every_s=line.hold_every_s,
            hold_ms=line.hold_ms,
            seed=line.seed,
        )
        self.relay: UdpLinkRelay | None = None
        self.ws: ClientConnection | None = None
        self.peer: Any = None  # aiortc's RTCPeerConnection
        self.channel: Any = None  # its input data channel, once bound
        self.peer_id: str | None = None  # the service's id of the peer
        self.state: dict[str, Any] | None = None
        self.states = 0
        self.seq = 0
        self.axes = {"x": 0.0, "y": 0.0, "z": 0.0, "yaw": 0.0, "zoom": 0.0}
        self.deadman = False
        self._bound = asyncio.Event()
        self._states: asyncio.Queue[dict[str, Any]] = asyncio.Queue()
        self.errors: asyncio.Queue[str] = asyncio.Queue()  # the service's error messages
        self._tasks: list[asyncio.Task[None]] = []

    async def open(self) -> None:
        """Connect the websocket through the proxy and, with a channel, the peer through the
        relay; start sending input and reading the state."""
        self.proxy.start()
        self.ws = await connect(
            f"ws://127.0.0.1:{self.proxy.port}/ws",
            additional_headers={"Authorization": f"Bearer {self.token}"},
            max_size=2**22,
        )
        self._tasks.append(asyncio.create_task(self._read()))
        if self.line.channel:
            await self._open_channel()
        self._tasks.append(asyncio.create_task(self._send_loop()))

    async def _open_channel(self) -> None:
        from aiortc import RTCPeerConnection, RTCSessionDescription

        self.peer = peer = RTCPeerConnection()
        channel = peer.createDataChannel("input", ordered=False, maxRetransmits=0)
        opened = asyncio.Event()
        channel.on("open", opened.set)
        await peer.setLocalDescription(await peer.createOffer())
        async with httpx.AsyncClient(timeout=15.0) as client:
            answer = await client.post(
                f"{self.http_base}/api/video/offer",
                json={"type": "offer", "sdp": remove_candidates(peer.localDescription.sdp)},
                headers={"Authorization": f"Bearer {self.token}"},
            )
        answer.raise_for_status()
        body = answer.json()
        self.relay = UdpLinkRelay(
            _first_ipv4_udp_candidate(body["sdp"]),
            delay_ms=self.line.delay_ms,
            jitter_ms=self.line.jitter_ms,
            loss=self.line.loss,
            seed=self.line.seed,
        )
        self.relay.start()
        sdp = rewrite_candidates(body["sdp"], "127.0.0.1", self.relay.port)
        await peer.setRemoteDescription(RTCSessionDescription(sdp, "answer"))
        await asyncio.wait_for(opened.wait(), OPEN_TIMEOUT_S)
        self.channel = channel
        self.peer_id = body["peer"]
        assert self.ws is not None
        await self.ws.send(json.dumps({"type": "input_channel", "peer": body["peer"]}))
        await asyncio.wait_for(self._bound.wait(), OPEN_TIMEOUT_S)

    async def close(self) -> None:
        """Stop sending, hang up, stop the proxy and the relay."""
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        if self.ws is not None:
            with contextlib.suppress(Exception):
                await asyncio.wait_for(self.ws.close(), 2.0)
        if self.peer is not None:
            await self.peer.close()
        self.proxy.stop()
        if self.relay is not None:
            self.relay.stop()

    # -- input --------------------------------------------------------------------------
    def send_now(self, message: dict[str, Any]) -> None:
        """Send one message by both paths (the websocket's queued, the channel's at once)."""
        text = json.dumps(message)
        if self.channel is not None and self.channel.readyState == "open":
            self.channel.send(text)
        if self.ws is not None:
            self._tasks.append(asyncio.create_task(self.ws.send(text)))

    def _input(self) -> dict[str, Any]:
        self.seq += 1
        return {"type": "input", "seq": self.seq, "axes": dict(self.axes), "deadman": self.deadman}

    async def _send_loop(self) -> None:
        loop = asyncio.get_running_loop()
        start = loop.time()
        ticks = 0
        while True:
            ticks += 1
            await asyncio.sleep(max(0.0, start + ticks * SEND_PERIOD_S - loop.time()))
            text = json.dumps(self._input())
            if self.channel is not None and self.channel.readyState == "open":
                self.channel.send(text)
            assert self.ws is not None
            await self.ws.send(text)  # TCP: in order, held with the stream

    # -- state --------------------------------------------------------------------------
    async def _read(self) -> None:
        assert self.ws is not None
        async for raw in self.ws:
            message = json.loads(raw)
            kind = message.get("type")
            if kind == "state":
                self.state = message
                self.states += 1
                self._states.put_nowait(message)
            elif kind == "input_channel":
                self._bound.set()
            elif kind == "error":
                self.errors.put_nowait(message["message"])

    async def next_state(self, timeout_s: float = 5.0) -> dict[str, Any]:
        """The next state the websocket brought (every one, in order: a burst after a held
        stream is read whole)."""
        return await asyncio.wait_for(self._states.get(), timeout_s)

    def skip_states(self) -> None:
        """Forget the states not read yet (before waiting for one that answers an act)."""
        while not self._states.empty():
            self._states.get_nowait()

    async def arm(self, timeout_s: float = 15.0) -> None:
        """Release, then press the deadman until the robots run."""
        deadline = time.monotonic() + timeout_s
        while True:
            self.deadman = False
            await asyncio.sleep(REARM_RELEASE_S)
            self.deadman = True
            self.skip_states()
            for _ in range(25):
                state = await self.next_state()
                if state["mode"] == "running":
                    return
            if time.monotonic() > deadline:
                raise TimeoutError(f"the robots did not run: {state['halt_reason']}")

    async def drive(self, seconds: float, leg_s: float = 2.0) -> Drive:
        """Drive the GR back and forth along y (``leg_s`` each way) for ``seconds``, the
        deadman held, re-arming (release and press) when the service asks for it."""
        await self.arm()
        drive = Drive()
        first = self.state
        assert first is not None
        last_position = first["gr"]["tool_position"]
        was_running = True
        started = time.monotonic()
        while (elapsed := time.monotonic() - started) < seconds:
            self.axes["y"] = 1.0 if int(elapsed / leg_s) % 2 == 0 else -1.0
            state = await self.next_state()
            position = state["gr"]["tool_position"]
            drive.travelled_m += math.dist(position, last_position)
            last_position = position
            running = state["mode"] == "running"
            if (running or state.get("holding")) and state["input_age_ms"] is not None:
                drive.input_age_ms.append(state["input_age_ms"])
            if was_running and not running and not state.get("holding"):
                drive.halts += 1
                drive.halt_reasons.append(state["halt_reason"])
            was_running = running or bool(state.get("holding"))
            if state["mode"] == "halted" and "release and press" in (state["halt_reason"] or ""):
                drive.rearms += 1
                await self.arm()
                was_running = True
        drive.seconds = time.monotonic() - started
        drive.holds = self.state["holds"] - first["holds"] if self.state else 0
        self.deadman = False
        self.axes["y"] = 0.0
        return drive
