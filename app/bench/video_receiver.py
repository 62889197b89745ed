"""A WebRTC viewer of a served camera, in a thread of its own: a console's browser as the
service sees it (one peer negotiated through ``POST /api/video/offer``), for the benches.
It decodes every frame it receives, as a browser would, and counts them."""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import threading

import httpx

from app.scheduling.thread_niceness import make_this_thread_nice


class VideoReceiver:
    """Receives the camera of the server at ``base_url`` with the session ``token``."""

    def __init__(self, base_url: str, token: str) -> None:
        self.base_url = base_url
        self.token = token
        self.frames = 0
        self.error: str | None = None
        self._loop = asyncio.new_event_loop()
        self._stop: asyncio.Event | None = None
        self._connected = threading.Event()
        self._thread = threading.Thread(target=self._run, name="video-receiver", daemon=True)

    def start(self, timeout_s: float = 20.0) -> None:
        """Negotiate and start receiving; returns once the first frame came."""
        self._thread.start()
        if not self._connected.wait(timeout_s):
            raise RuntimeError(f"no video frame within {timeout_s:g} s: {self.error}")

    def stop(self) -> None:
        """Close the peer."""
        if self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10.0)

    def _run(self) -> None:
        # A console's browser runs on another machine: here it yields the shared cores.
        make_this_thread_nice()
        self._loop.set_default_executor(
            concurrent.futures.ThreadPoolExecutor(max_workers=2, initializer=make_this_thread_nice)
        )
        self._loop.run_until_complete(self._receive())
        self._loop.close()

    async def _receive(self) -> None:
        from aiortc import RTCPeerConnection, RTCSessionDescription

        self._stop = asyncio.Event()
        peer = RTCPeerConnection()
        peer.addTransceiver("video", direction="recvonly")
        readers: list[asyncio.Task[None]] = []

        async def read(track) -> None:
            with contextlib.suppress(Exception):  # the track ends with the peer
                while True:
                    await track.recv()
                    self.frames += 1
                    self._connected.set()

        peer.on("track", lambda track: readers.append(asyncio.ensure_future(read(track))))
        try:
            await peer.setLocalDescription(await peer.createOffer())
            headers = {"Authorization": f"Bearer {self.token}"}
            async with httpx.AsyncClient(base_url=self.base_url, headers=headers, timeout=20.0) as client:
                answer = await client.post(
                    "/api/video/offer", json={"type": "offer", "sdp": peer.localDescription.sdp}
                )
                answer.raise_for_status()
                body = answer.json()
            await peer.setRemoteDescription(RTCSessionDescription(sdp=body["sdp"], type=body["type"]))
            await self._stop.wait()
        except Exception as error:
            self.error = f"{type(error).__name__}: {error}"
        finally:
            await peer.close()
            for reader in readers:
                reader.cancel()
