"""The WebRTC peer connections of the consoles, on a loop of their own: the camera's video
to them and their joystick input, on an unordered data channel, back.

aiortc runs on an asyncio event loop in a thread of :class:`VideoPeers` (never the web
server's loop): ICE, DTLS, RTP and RTCP, and the encoders in that loop's executor. The web
side hands it a browser's offer (:meth:`VideoPeers.answer`, a concurrent future) and gets
the answer, with every ICE candidate gathered (no trickle), back.

Each peer sends one :class:`~app.video.camera_track.CameraTrack` of the one camera source
(none without a camera: a peer then carries the input channel only). A data channel the
console opens with the label ``input`` (unordered, no retransmits: a lost datagram costs one
input sample, never the ones behind it) hands each of its messages, in this loop's thread,
to ``on_input``; :meth:`VideoPeers.send` sends on it from any thread (the acks).
A peer is closed when its connection fails or closes, when it has not connected within
``CONNECT_TIMEOUT_S``, or when the web side closes it (a logout, an ended session,
:meth:`VideoPeers.close`).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import logging
import threading
import uuid
from collections.abc import Callable, Coroutine
from dataclasses import dataclass, field
from typing import Any, TypeVar

from aiortc import (
    RTCConfiguration,
    RTCIceServer,
    RTCPeerConnection,
    RTCRtpSender,
    RTCSessionDescription,
)
from aiortc.codecs import h264, vpx

from app.scheduling.thread_niceness import make_this_thread_nice
from app.video.camera_source import CameraSource
from app.video.camera_track import CameraTrack

log = logging.getLogger(__name__)
CONNECT_TIMEOUT_S = 15.0  # [s] a peer that has not connected by then is closed
CODECS = {"vp8": "video/VP8", "h264": "video/H264"}
INPUT_LABEL = "input"  # the data channel of joystick input (any other label is closed)
T = TypeVar("T")


class VideoOfferError(ValueError):
    """An offer that cannot be answered: malformed, or asking for neither video nor input."""


@dataclass(frozen=True)
class IceServer:
    """A STUN or TURN server the peers may use (``urls``: ``stun:host:port``, ``turn:…``)."""

    urls: tuple[str, ...]
    username: str | None = None
    credential: str | None = None


@dataclass
class _Peer:
    id: str
    connection: RTCPeerConnection
    tracks: list[CameraTrack]  # the left eye's (or the one camera's), then the right eye's
    label: str  # who it is, for the log
    connected: asyncio.Event = field(default_factory=asyncio.Event)
    channel: Any = None  # the console's input data channel (aiortc's RTCDataChannel), once open


class VideoPeers:
    """The camera's WebRTC peers, in their own event loop thread.

    Parameters:
        source: the camera (a stereo camera's left eye); None: no camera, the peers carry
            the consoles' input channel only.
        right: a stereo camera's right eye (None: one camera). An offer with two video
            transceivers gets the left eye on the first and the right on the second.
        ice_servers: STUN / TURN servers (none: host candidates only, a LAN).
        codec: ``vp8`` or ``h264``, the one the answer offers.
        max_bitrate_bps: the most an encoder may send [bit/s].
        max_peers: peers at once; one more is refused.
        on_input: called in the peers' thread with (peer id, message text) for every
            message on a peer's input channel.
    """

    def __init__(
        self,
        source: CameraSource | None,
        *,
        right: CameraSource | None = None,
        ice_servers: tuple[IceServer, ...] = (),
        codec: str = "vp8",
        max_bitrate_bps: int = 1_500_000,
        max_peers: int = 8,
        on_input: Callable[[str, str], None] | None = None,
    ) -> None:
        if codec not in CODECS:
            raise ValueError(f"codec must be one of {sorted(CODECS)}, got {codec!r}")
        self.source = source
        self.right = right
        self.eyes: tuple[CameraSource, ...] = ()
        if source is not None:
            self.eyes = (source, right) if right is not None else (source,)
        self.on_input = on_input
        self.ice_servers = ice_servers
        self.codec = codec
        self.max_bitrate_bps = max_bitrate_bps
        self.max_peers = max_peers
        self._peers: dict[str, _Peer] = {}
        self._loop = asyncio.new_event_loop()
        # The encoders run in the loop's executor: its threads are nice like the loop's own.
        self._loop.set_default_executor(
            concurrent.futures.ThreadPoolExecutor(
                max_workers=4, thread_name_prefix="video-encoder", initializer=make_this_thread_nice
            )
        )
        self._thread = threading.Thread(target=self._run_loop, name="video-peers", daemon=True)

    # -- life cycle (from any thread) ------------------------------------------------------
    def start(self) -> None:
        """Start the peers' event loop thread."""
        # aiortc's encoders take their bounds from their modules (the receiver's estimate
        # moves the target within them): the setting caps every encoder of this process.
        for codec in (vpx, h264):
            codec.MAX_BITRATE = self.max_bitrate_bps  # type: ignore[attr-defined]  # aiortc's module constant
            codec.DEFAULT_BITRATE = min(codec.DEFAULT_BITRATE, self.max_bitrate_bps)  # type: ignore[attr-defined]  # as above
            codec.MIN_BITRATE = min(codec.MIN_BITRATE, self.max_bitrate_bps)  # type: ignore[attr-defined]  # as above
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Close every peer and stop the loop."""
        if not self._thread.is_alive():
            return
        try:
            self._run(self._close_all(), timeout_s)
        except (TimeoutError, concurrent.futures.TimeoutError):
            log.warning("video peers did not close within %.0f s", timeout_s)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout_s)

    def _run_loop(self) -> None:
        make_this_thread_nice()  # the control loop and the web server come first
        self._loop.run_forever()

    def _run(self, coroutine: Coroutine[Any, Any, T], timeout_s: float) -> T:
        return asyncio.run_coroutine_threadsafe(coroutine, self._loop).result(timeout_s)

    # -- the web side's calls --------------------------------------------------------------
    def answer(self, sdp: str, label: str) -> concurrent.futures.Future[tuple[str, str]]:
        """Answer a browser's offer: a future of (peer id, answer SDP).

        The future raises :class:`VideoOfferError` for an offer that cannot be answered and
        :class:`OverflowError` when ``max_peers`` are connected.
        """
        return asyncio.run_coroutine_threadsafe(self._answer(sdp, label), self._loop)

    def close(self, peer_id: str) -> None:
        """Close one peer (returns at once; unknown ids are ignored)."""
        if self._thread.is_alive():
            asyncio.run_coroutine_threadsafe(self._close(peer_id, "closed by the service"), self._loop)

    def send(self, peer_id: str, text: str) -> None:
        """From any thread: send ``text`` on the peer's input channel, if it is open (else
        nothing: the websocket carries the same)."""
        if self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._send, peer_id, text)

    def _send(self, peer_id: str, text: str) -> None:
        peer = self._peers.get(peer_id)
        if peer is not None and peer.channel is not None and peer.channel.readyState == "open":
            peer.channel.send(text)

    def alive(self, peer_id: str) -> bool:
        """Whether the peer is still open."""
        return peer_id in self._peers

    @property
    def count(self) -> int:
        """Peers open now."""
        return len(self._peers)

    # -- on the peers' loop ----------------------------------------------------------------
    async def _answer(self, sdp: str, label: str) -> tuple[str, str]:
        if len(self._peers) >= self.max_peers:
            raise OverflowError(f"{self.max_peers} video viewers are connected already")
        configuration = RTCConfiguration(
            iceServers=[
                RTCIceServer(urls=list(s.urls), username=s.username, credential=s.credential)
                for s in self.ice_servers
            ]
        )
        connection = RTCPeerConnection(configuration)
        # A console that shows one eye offers one video: it gets the left (or only) camera.
        asked = sum(1 for line in sdp.splitlines() if line.startswith("m=video"))
        wants_input = any(line.startswith("m=application") for line in sdp.splitlines())
        eyes = self.eyes[: max(1, asked)] if asked or not wants_input else ()
        peer = _Peer(uuid.uuid4().hex, connection, [CameraTrack(eye, self._loop) for eye in eyes], label)
        try:
            # The cameras' transceivers first, with the one codec: aiortc settles an offer's
            # codecs as it reads it, and takes these transceivers for the offer's videos,
            # in order (left, then right).
            wanted = CODECS[self.codec].lower()
            codecs = [c for c in RTCRtpSender.getCapabilities("video").codecs if c.mimeType.lower() == wanted]
            transceivers = []
            for track in peer.tracks:
                transceiver = connection.addTransceiver(track, direction="sendonly")
                transceiver.setCodecPreferences(codecs)
                transceivers.append(transceiver)
            try:
                await connection.setRemoteDescription(RTCSessionDescription(sdp=sdp, type="offer"))
            except Exception as error:  # aiortc's parser raises whatever it trips on
                raise VideoOfferError(
                    f"the offer is not a session description aiortc reads: {error}"
                ) from None
            if not transceivers and not wants_input:
                raise VideoOfferError("the offer asks for neither video nor an input channel")
            if any(transceiver.mid is None for transceiver in transceivers):
                raise VideoOfferError("the offer asks for no video")
            try:
                await connection.setLocalDescription(await connection.createAnswer())
            except Exception as error:  # no codec in common, a direction that cannot be met
                raise VideoOfferError(f"the offer cannot be answered: {error}") from None
        except BaseException:
            for track in peer.tracks:
                track.stop()
            await connection.close()
            raise
        self._peers[peer.id] = peer

        @connection.on("connectionstatechange")
        async def on_state() -> None:
            state = connection.connectionState
            if state == "connected":
                peer.connected.set()
            elif state in ("failed", "closed"):
                await self._close(peer.id, f"connection {state}")

        @connection.on("datachannel")
        def on_channel(channel: Any) -> None:
            if channel.label != INPUT_LABEL or peer.channel is not None:
                channel.close()
                return
            peer.channel = channel

            @channel.on("message")
            def on_message(message: str | bytes) -> None:
                if self.on_input is not None:
                    text = message if isinstance(message, str) else message.decode("utf-8", "replace")
                    self.on_input(peer.id, text)

        self._loop.create_task(self._expire(peer))
        log.info("video to %s (%d viewers)", label, len(self._peers))
        return peer.id, connection.localDescription.sdp

    async def _expire(self, peer: _Peer) -> None:
        try:
            await asyncio.wait_for(peer.connected.wait(), CONNECT_TIMEOUT_S)
        except TimeoutError:
            await self._close(peer.id, f"not connected within {CONNECT_TIMEOUT_S:.0f} s")

    async def _close(self, peer_id: str, reason: str) -> None:
        peer = self._peers.pop(peer_id, None)
        if peer is None:
            return
        for track in peer.tracks:
            track.stop()
        await peer.connection.close()
        log.info("video to %s ended: %s (%d viewers)", peer.label, reason, len(self._peers))

    async def _close_all(self) -> None:
        for peer_id in list(self._peers):
            await self._close(peer_id, "the service stops")
