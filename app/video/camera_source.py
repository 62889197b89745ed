"""The camera platform's camera: frames from anything FFmpeg opens, in a thread of their own.

``LCP_CAMERA_SOURCE`` names the source (:func:`parse_source`): a V4L2 device
(``/dev/video0``), an RTSP or HTTP URL (an IP camera's H.264 or MJPEG stream), a video file
(played in a loop, for rehearsals and demos) or an FFmpeg lavfi graph
(``lavfi:testsrc2=size=640x480:rate=30``). This module is the only one that knows where
frames come from: :class:`CameraSource` opens the source with PyAV, decodes it in its own
thread (PyAV's decoding runs without the GIL) and keeps only the newest frame, with the
wall time it was captured; the WebRTC tracks (:mod:`app.video.camera_track`) wait for the
next one. A file or a lavfi graph is paced at its frame rate (a device or a stream paces
itself), so that frame ``k`` of a paced source is released at ``paced_epoch + k / fps``.

A source that cannot be opened, stops, or sends garbage is reported (``status`` "lost",
with the reason) and opened again with a back-off of 0.5 s doubling to 5 s; nothing else
of the service depends on it.
"""

from __future__ import annotations

import fractions
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import av
import av.error

from app.scheduling.thread_niceness import make_this_thread_nice
from app.video.source_spec import SourceSpec

log = logging.getLogger(__name__)
BACKOFF_FIRST_S = 0.5  # [s] before the first retry of a lost source
BACKOFF_MAX_S = 5.0  # [s] the longest wait between two retries
OPEN_TIMEOUT_S = 5.0  # [s] FFmpeg's wait for a source to open
READ_TIMEOUT_S = 1.0  # [s] FFmpeg's wait for the next packet of an open source
FPS_WINDOW_S = 2.0  # [s] frames counted for the measured frame rate
RTP_VIDEO_CLOCK_HZ = 90_000  # the RTP clock of video (RFC 3551)
SourceStatus = Literal["starting", "live", "lost", "stopped"]


@dataclass(frozen=True)
class CapturedFrame:
    """One decoded frame and when it was captured."""

    frame: av.VideoFrame
    number: int  # frames released since the source (last) opened, from 0
    wall_time_s: float  # [s] since the Unix epoch, when it was released
    monotonic_s: float  # [s] the same instant on the monotonic clock


@dataclass(frozen=True)
class SourceFacts:
    """What the console and the API say of the camera."""

    status: SourceStatus
    error: str | None  # why it was lost, last
    width: int | None  # [px] of the newest frame
    height: int | None
    fps: float  # [1/s] frames released over the last FPS_WINDOW_S
    frames: int  # released since the service started
    opens: int  # times the source was opened (1 unless it was lost)
    attempts: int  # times opening it was tried
    paced_epoch_s: float | None  # [s, Unix] release of frame 0 of a paced source (else None)
    nominal_fps: float  # [1/s] the pacing rate of a paced source


class CameraSource:
    """Opens, decodes and paces one camera source in a daemon thread.

    Parameters:
        spec: what to open (:func:`parse_source`).
        fps: the frame rate files and lavfi graphs are paced at, and asked of a device [1/s].
        width, height: the size frames are scaled to [px] (None: as they come).
        options: FFmpeg's options for opening the source (``rtsp_transport``, ``video_size``...).
        name: the capture thread's name (``camera-source-right`` for a stereo camera's right eye).
    """

    def __init__(
        self,
        spec: SourceSpec,
        *,
        fps: float = 30.0,
        width: int | None = None,
        height: int | None = None,
        options: dict[str, str] | None = None,
        name: str = "camera-source",
    ) -> None:
        self.spec = spec
        self.fps = fps
        self.size = (width, height) if width and height else None
        self.options = dict(options or {})
        if spec.kind == "device":
            self.options.setdefault("framerate", f"{fps:g}")
            if self.size:
                self.options.setdefault("video_size", f"{width}x{height}")
        self._condition = threading.Condition()
        self._latest: CapturedFrame | None = None
        self._listeners: list[Callable[[], None]] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._status: SourceStatus = "starting"
        self._error: str | None = None
        self._frames = 0
        self._opens = 0
        self._attempts = 0
        self._recent: list[float] = []  # monotonic release times within FPS_WINDOW_S
        self._epoch: float | None = None
        self._started = time.monotonic()

    # -- life cycle ------------------------------------------------------------------------
    def start(self) -> None:
        """Start the capture thread."""
        self._thread.start()

    def stop(self, timeout_s: float = 3.0) -> None:
        """Stop capturing (the thread ends within a read timeout)."""
        self._stop.set()
        with self._condition:
            self._condition.notify_all()
        self._thread.join(timeout_s)
        self._status = "stopped"

    def on_frame(self, listener: Callable[[], None]) -> None:
        """Call ``listener()`` (from the capture thread, so: quick) after every new frame."""
        with self._condition:
            self._listeners = [*self._listeners, listener]

    def remove_listener(self, listener: Callable[[], None]) -> None:
        """Stop calling ``listener`` (a viewer left)."""
        with self._condition:
            self._listeners = [other for other in self._listeners if other != listener]

    # -- readers ---------------------------------------------------------------------------
    def latest(self) -> CapturedFrame | None:
        """The newest frame, or None before the first."""
        return self._latest

    def wait_newer(self, previous: CapturedFrame | None, timeout_s: float) -> CapturedFrame | None:
        """The newest frame once it is another than ``previous``, waiting up to
        ``timeout_s``; None when none came (or the source stopped)."""
        deadline = time.monotonic() + timeout_s
        with self._condition:
            while not self._stop.is_set():
                latest = self._latest
                if latest is not None and latest is not previous:
                    return latest
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._condition.wait(left)
        return None

    def facts(self) -> SourceFacts:
        """The source's status and figures now."""
        latest = self._latest
        now = time.monotonic()
        recent = [t for t in self._recent if t >= now - FPS_WINDOW_S]
        fps = (len(recent) - 1) / (recent[-1] - recent[0]) if len(recent) > 2 else 0.0
        if self._status == "live" and (latest is None or now - latest.monotonic_s > 1.0):
            status: SourceStatus = "lost"  # open, but no frame for a second: a stalled source
            error: str | None = self._error or "no frame for over 1 s"
        else:
            status, error = self._status, self._error
        return SourceFacts(
            status=status,
            error=error,
            width=latest.frame.width if latest else None,
            height=latest.frame.height if latest else None,
            fps=fps,
            frames=self._frames,
            opens=self._opens,
            attempts=self._attempts,
            paced_epoch_s=self._epoch if self.spec.paced else None,
            nominal_fps=self.fps,
        )

    # -- the capture thread ----------------------------------------------------------------
    def _run(self) -> None:
        make_this_thread_nice()  # the control loop and the web server come first
        backoff = BACKOFF_FIRST_S
        while not self._stop.is_set():
            began = time.monotonic()
            try:
                self._capture()
            except (av.error.FFmpegError, OSError, ValueError, RuntimeError) as error:
                self._lose(f"{type(error).__name__}: {error}")
            except Exception as error:  # a decoder's surprise must not end the thread
                log.exception("camera source failed")
                self._lose(f"{type(error).__name__}: {error}")
            else:
                if self._stop.is_set():
                    return
                self._lose("the source ended")
            if time.monotonic() - began > 10.0:
                backoff = BACKOFF_FIRST_S  # it ran a while: a new fault, not the same one
            self._stop.wait(backoff)
            backoff = min(2.0 * backoff, BACKOFF_MAX_S)

    def _lose(self, reason: str) -> None:
        if self._status != "lost" or self._error != reason:
            log.warning("camera source %s lost: %s", self.spec.target, reason)
        self._status, self._error = "lost", reason

    def _open(self) -> Any:
        self._attempts += 1
        return av.open(
            self.spec.target,
            format=self.spec.format,
            options=self.options,
            timeout=(OPEN_TIMEOUT_S, READ_TIMEOUT_S),
        )

    def _capture(self) -> None:
        container = self._open()
        try:
            stream = container.streams.video[0]
            stream.thread_type = "AUTO"
            self._opens += 1
            number = 0
            epoch: float | None = None
            while not self._stop.is_set():
                for frame in container.decode(stream):
                    if self._stop.is_set():
                        return
                    if epoch is None:
                        epoch = time.monotonic()
                        self._epoch = time.time()
                    if self.spec.paced:
                        due = epoch + number / self.fps
                        delay = due - time.monotonic()
                        if delay > 0 and self._stop.wait(delay):
                            return
                        if delay < -1.0:  # over a second behind (a stall): pace afresh
                            epoch = time.monotonic() - number / self.fps
                            self._epoch = time.time() - number / self.fps
                    self._release(frame, number)
                    number += 1
                if self.spec.kind != "file":
                    return  # a device or a stream that ends is lost; a graph too
                container.seek(0)  # a file plays in a loop
        finally:
            container.close()

    def _release(self, frame: av.VideoFrame, number: int) -> None:
        if self.size is not None and (frame.width, frame.height) != self.size:
            frame = frame.reformat(width=self.size[0], height=self.size[1])
        now = time.monotonic()
        # One timestamp for every viewer's encoder (RTP's 90 kHz clock, modulo its 32 bits):
        # the tracks share this frame and never change it.
        frame.pts = round((now - self._started) * RTP_VIDEO_CLOCK_HZ) % 2**32
        frame.time_base = fractions.Fraction(1, RTP_VIDEO_CLOCK_HZ)
        captured = CapturedFrame(frame, number, time.time(), now)
        with self._condition:
            self._latest = captured
            self._condition.notify_all()
        self._frames += 1
        self._status, self._error = "live", None
        self._recent = [t for t in self._recent if t >= now - FPS_WINDOW_S] + [now]
        for listener in self._listeners:
            listener()
