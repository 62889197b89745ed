"""One viewer's WebRTC video track of the camera: always the newest frame, never a queue.

Every viewer (the operator in control and each observer) gets a :class:`CameraTrack` of the
one :class:`~app.video.camera_source.CameraSource`: capture and decoding happen once, and a
viewer whose encoder or link is slow skips to the newest frame instead of falling behind.
The frames carry the source's timestamps, so the track never changes them.
"""

from __future__ import annotations

import asyncio
import contextlib

import av
from aiortc import MediaStreamTrack
from aiortc.mediastreams import MediaStreamError

from app.video.camera_source import CameraSource, CapturedFrame


class CameraTrack(MediaStreamTrack):
    """An aiortc video track that returns the camera's next frame on each ``recv()``."""

    kind = "video"

    def __init__(self, source: CameraSource, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__()
        self._source = source
        self._wake_loop = loop
        self._new = asyncio.Event()
        self._sent: CapturedFrame | None = None
        self.frames_sent = 0
        source.on_frame(self._signal)

    def _signal(self) -> None:
        """A new frame (called in the capture thread)."""
        with contextlib.suppress(RuntimeError):  # the loop is closed: the service stops
            self._wake_loop.call_soon_threadsafe(self._new.set)

    async def recv(self) -> av.VideoFrame:
        """The newest frame once there is one this track has not sent."""
        while True:
            if self.readyState != "live":
                raise MediaStreamError
            self._new.clear()
            latest = self._source.latest()
            if latest is not None and latest is not self._sent:
                self._sent = latest
                self.frames_sent += 1
                return latest.frame
            await self._new.wait()

    def stop(self) -> None:
        """End the track and stop listening to the source."""
        self._source.remove_listener(self._signal)
        self._new.set()
        super().stop()
