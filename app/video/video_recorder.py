"""Records the camera's video beside each session recording, in a thread of the web process.

The control process names the session's recording (the state's ``recording.file``); the
web side hands that name to :meth:`VideoRecorder.follow` whenever it changes, and this
thread writes the camera's frames to ``video/{id}.mcap`` (:mod:`app.recording.video_file`)
until the name changes or goes. Frames are encoded once more for the file (H.264 with
libx264, fast and without B-frames, a keyframe every second), apart from the viewers'
WebRTC encoders: a file must be decodable from any keyframe, a viewer's stream adapts to
its link. When encoding falls behind, the thread takes the newest frame and counts the
ones it skipped; the camera and its viewers never wait for it. A write that fails ends
the video file with the reason in :meth:`VideoRecorder.facts`; the next session tries
again.
"""

from __future__ import annotations

import fractions
import logging
import threading
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import av

from app.recording.video_file import RIGHT_VIDEO_TOPIC, VIDEO_TOPIC, VideoFile, video_path
from app.scheduling.thread_niceness import make_this_thread_nice
from app.video.camera_source import RTP_VIDEO_CLOCK_HZ, CameraSource, CapturedFrame

log = logging.getLogger(__name__)
BITRATE_BPS = 2_000_000  # [bit/s] of the recorded video (640×480 @ 30 fps: some 0.9 GB an hour)
WAIT_S = 0.25  # [s] the longest the thread waits for a frame before it looks at its orders


@dataclass(frozen=True)
class VideoRecordingFacts:
    """The session's video file, as the API lists it."""

    recording: str | None  # the session recording it goes with
    bytes: int
    frames: int  # written to it
    skipped: int  # frames the encoder was too late for, since the service started
    error: str | None


class VideoRecorder:
    """Writes the camera's frames to the video file of the session being recorded."""

    def __init__(
        self,
        source: CameraSource,
        folder: Path,
        *,
        fps: float,
        right: CameraSource | None = None,
        bitrate_bps: int = BITRATE_BPS,
    ) -> None:
        self.source = source
        self.right = right  # a stereo camera's right eye, on its own channel of the same file
        self.folder = folder
        self.fps = fps
        self.bitrate_bps = bitrate_bps
        self._wanted: str | None = None  # the recording the web side says is being made
        self._file: VideoFile | None = None
        self._recording: str | None = None
        self._encoders: dict[str, av.VideoCodecContext] = {}  # by channel
        self._skipped = 0
        self._error: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="video-recorder", daemon=True)

    def start(self) -> None:
        """Start the writer thread."""
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Finish the video file in progress and stop."""
        self._stop.set()
        self._thread.join(timeout_s)

    def follow(self, recording: str | None) -> None:
        """The session recording now being made (None: none); from any thread, at once."""
        self._wanted = recording

    def facts(self) -> VideoRecordingFacts:
        """The video file in progress, its size, the frames skipped, any error."""
        current = self._file
        return VideoRecordingFacts(
            self._recording if current is not None else None,
            current.size if current is not None else 0,
            current.frames if current is not None else 0,
            self._skipped,
            self._error,
        )

    # -- the writer thread ------------------------------------------------------------------
    def _run(self) -> None:
        make_this_thread_nice()  # the control loop and the web server come first
        previous: CapturedFrame | None = None
        previous_right: CapturedFrame | None = None
        while not self._stop.is_set():
            wanted = self._wanted
            if wanted != self._recording:
                self._close("the session's recording ended")
                if wanted is not None:
                    self._open(wanted)
            frame = self.source.wait_newer(previous, WAIT_S)  # the left eye paces the thread
            if frame is not None:
                if previous is not None and frame.number > previous.number + 1:
                    self._skipped += frame.number - previous.number - 1
                previous = frame
                self._write_safely(VIDEO_TOPIC, frame)
            if self.right is not None:
                right = self.right.latest()
                if right is not None and right is not previous_right:
                    previous_right = right
                    self._write_safely(RIGHT_VIDEO_TOPIC, right)
        self._close("the service stops")

    def _write_safely(self, topic: str, frame: CapturedFrame) -> None:
        if self._file is None:
            return
        try:
            self._write(topic, frame)
        except Exception as error:  # a full disk, an encoder's refusal
            self._fail(error)

    def _open(self, recording: str) -> None:
        self._recording = recording
        try:
            self._file = VideoFile(
                video_path(self.folder, recording),
                {
                    "recording": recording,
                    "camera": self.source.spec.kind,
                    "fps": f"{self.fps:g}",
                    "start": datetime.now(UTC).isoformat(),
                    "stereo": str(self.right is not None).lower(),
                },
                stereo=self.right is not None,
            )
            self._error = None
        except Exception as error:
            self._fail(error)

    def _close(self, reason: str) -> None:
        current, self._file = self._file, None
        self._recording = None
        for topic, encoder in self._encoders.items():
            try:
                for packet in encoder.encode(None):  # the frames still in the encoder
                    if current is not None:
                        current.write_frame(_time_ns(packet.pts), bytes(packet), topic)
            except Exception as error:
                log.debug("video encoder flush failed: %s", error)
        self._encoders = {}
        if current is None:
            return
        try:
            current.finish({"end": datetime.now(UTC).isoformat(), "ended_by": reason})
        except Exception as error:
            self._fail(error)

    def _fail(self, error: Exception) -> None:
        self._error = f"{type(error).__name__}: {error}"
        log.error("the session's video stops recording: %s", self._error)
        current, self._file = self._file, None
        self._encoders = {}
        if current is not None:
            current.abandon()

    def _write(self, topic: str, captured: CapturedFrame) -> None:
        frame = captured.frame
        encoder = self._encoders.get(topic)
        if encoder is None or (encoder.width, encoder.height) != (frame.width, frame.height):
            encoder = self._encoders[topic] = self._new_encoder(frame.width, frame.height)
        # A copy: the frame is shared with the viewers' tracks (its timestamp is theirs), and
        # a decoded frame's picture type would make the encoder start every frame afresh.
        source = frame if frame.format.name == "yuv420p" else frame.reformat(format="yuv420p")
        picture = av.VideoFrame.from_ndarray(source.to_ndarray(), format="yuv420p")
        picture.pts = int(captured.wall_time_s * RTP_VIDEO_CLOCK_HZ)
        picture.time_base = fractions.Fraction(1, RTP_VIDEO_CLOCK_HZ)
        assert self._file is not None
        for packet in encoder.encode(picture):
            self._file.write_frame(_time_ns(packet.pts), bytes(packet), topic)

    def _new_encoder(self, width: int, height: int) -> av.VideoCodecContext:
        encoder = av.CodecContext.create("libx264", "w")
        assert isinstance(encoder, av.VideoCodecContext)
        encoder.width, encoder.height = width, height
        encoder.pix_fmt = "yuv420p"
        encoder.time_base = fractions.Fraction(1, RTP_VIDEO_CLOCK_HZ)
        encoder.bit_rate = self.bitrate_bps
        keyint = max(1, round(self.fps))
        encoder.options = {
            "preset": "ultrafast",
            "tune": "zerolatency",
            "x264-params": f"keyint={keyint}:min-keyint={keyint}:scenecut=0:bframes=0:repeat-headers=1",
        }
        encoder.open()
        return encoder


def _time_ns(pts: int | None) -> int:
    """A packet's capture time [ns, Unix] from its pts on the 90 kHz clock."""
    return round((pts or 0) * 1e9 / RTP_VIDEO_CLOCK_HZ)
