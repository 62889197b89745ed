"""A WebRTC data channel through the UDP link relay: two aiortc peers on loopback, the
answer rewritten to offer the relay, whose target is the answerer's real candidate; ICE,
DTLS and SCTP pass through it, and joystick messages on an unordered, unreliable channel
arrive but for about the share that the link loses."""

from __future__ import annotations

import asyncio
import ipaddress

import pytest
from aiortc import RTCDataChannel, RTCPeerConnection, RTCSessionDescription
from aiortc.sdp import SessionDescription

from app.bench.udp_link_relay import UdpLinkRelay, remove_candidates, rewrite_candidates

pytestmark = pytest.mark.slow  # a WebRTC call through the relay

MESSAGES, RATE_HZ = 200, 100.0
OPEN_TIMEOUT_S = 10.0  # a handshake's datagram lost costs a retransmission (0.5 s to 1 s)


def _first_ipv4_udp_candidate(sdp: str) -> tuple[str, int]:
    """The host and port of the SDP's first IPv4 UDP candidate, 127.0.0.1's if there is one
    (aioice leaves loopback out, so it is mostly the machine's first address)."""
    candidates = [
        (candidate.ip, candidate.port)
        for media in SessionDescription.parse(sdp).media
        for candidate in media.ice_candidates
        if candidate.protocol.lower() == "udp" and ipaddress.ip_address(candidate.ip).version == 4
    ]
    assert candidates, f"no IPv4 UDP candidate in the answer:\n{sdp}"
    return next((c for c in candidates if c[0] == "127.0.0.1"), candidates[0])


async def _send_through_the_relay() -> tuple[UdpLinkRelay, list[str]]:
    offerer, answerer = RTCPeerConnection(), RTCPeerConnection()
    channel = offerer.createDataChannel("joystick", ordered=False, maxRetransmits=0)
    opened = asyncio.Event()
    channel.on("open", opened.set)
    received: list[str] = []

    @answerer.on("datachannel")
    def listen(remote: RTCDataChannel) -> None:
        remote.on("message", received.append)

    relay: UdpLinkRelay | None = None
    try:
        await offerer.setLocalDescription(await offerer.createOffer())
        # The offer goes directly, but without its candidates: given them, the answerer's
        # direct checks succeed first and the link chosen bypasses the relay.
        offer = remove_candidates(offerer.localDescription.sdp)
        await answerer.setRemoteDescription(RTCSessionDescription(offer, "offer"))
        await answerer.setLocalDescription(await answerer.createAnswer())
        answer = answerer.localDescription.sdp
        # Seed 2 loses none of the first 70 datagrams (the handshakes), then 2 %, each way.
        relay = UdpLinkRelay(
            _first_ipv4_udp_candidate(answer), delay_ms=25.0, jitter_ms=8.0, loss=0.02, seed=2
        )
        relay.start()
        answer = rewrite_candidates(answer, "127.0.0.1", relay.port)
        await offerer.setRemoteDescription(RTCSessionDescription(answer, "answer"))
        await asyncio.wait_for(opened.wait(), OPEN_TIMEOUT_S)

        loop = asyncio.get_running_loop()
        start_s = loop.time()
        for number in range(MESSAGES):
            await asyncio.sleep(start_s + number / RATE_HZ - loop.time())
            channel.send(f'{{"number": {number}, "axes": [0.5, -0.25]}}')
        await asyncio.sleep(0.3)  # the last ones on their way: 33 ms at most
        return relay, received
    finally:
        await offerer.close()
        await answerer.close()
        if relay is not None:
            relay.stop()


def test_a_data_channel_opens_and_carries_the_messages_through_the_relay() -> None:
    relay, received = asyncio.run(_send_through_the_relay())

    assert len(set(received)) == len(received)
    assert 0.9 * MESSAGES <= len(received) <= MESSAGES
    # Every message came through the relay (one datagram each at least), and the answerer's
    # acknowledgements went back through it.
    assert relay.datagrams_to_target >= len(received)
    assert relay.datagrams_to_client >= 0.5 * len(received)
    assert len(relay.clients) == 1
