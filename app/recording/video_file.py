"""A session's camera video as an MCAP file of its own: ``foxglove.CompressedVideo``, H.264.

The session recording (:mod:`app.recording.session_file`) is written by the control
process; the camera lives in the web process, so its video goes to a second file of the
session, ``video/{recording id}.mcap`` in the recordings' folder, that Foxglove opens
beside the first (both files at once). One message per frame on ``/camera/video``: an
H.264 access unit in Annex B, SPS and PPS before every keyframe, a keyframe every second,
as Foxglove's schema asks. zstd chunks are flushed at least once a second, so a crash loses
at most that; the next start finishes the file (:func:`~app.recording.recordings_folder.finish_unfinished`).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import BinaryIO

from foxglove.messages import CompressedVideo
from mcap.writer import CompressionType, Writer

from app.recording.recordings_folder import VIDEO_FOLDER
from app.recording.session_file import CHUNK_BYTES, FLUSH_INTERVAL_S
from app.recording.topics import timestamp

VIDEO_TOPIC = "/camera/video"  # the camera, or a stereo camera's left eye
RIGHT_VIDEO_TOPIC = "/camera/right/video"  # a stereo camera's right eye
CAMERA_FRAME = "camera"  # the FR's camera frame in the session's /tf


def video_path(folder: Path, recording_id: str) -> Path:
    """Where the video of the recording ``recording_id`` is (or would be)."""
    return folder / VIDEO_FOLDER / f"{recording_id}.mcap"


class VideoFile:
    """One session's video file as it is written (by the video recorder's thread only)."""

    def __init__(self, path: Path, metadata: dict[str, str], *, stereo: bool = False) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._stream: BinaryIO = open(path, "xb")  # noqa: SIM115  # lives until finish()
        self._writer = Writer(self._stream, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="learning-camera")
        self._writer.add_metadata("session", metadata)
        schema = CompressedVideo.get_schema()
        schema_id = self._writer.register_schema(schema.name, schema.encoding, bytes(schema.data))
        topics = (VIDEO_TOPIC, RIGHT_VIDEO_TOPIC) if stereo else (VIDEO_TOPIC,)
        self._channels = {
            topic: self._writer.register_channel(topic, "protobuf", schema_id) for topic in topics
        }
        self._writer.flush()
        self._flushed_at = time.monotonic()
        self._bytes = self._stream.tell()
        self.frames = 0

    def write(self, time_ns: int, access_unit: bytes, topic: str = VIDEO_TOPIC) -> None:
        """Add one frame (``access_unit``: H.264, Annex B) captured at ``time_ns`` [ns, Unix]
        to ``topic`` (the right eye's: :data:`RIGHT_VIDEO_TOPIC`)."""
        message = CompressedVideo(
            timestamp=timestamp(time_ns), frame_id=CAMERA_FRAME, data=access_unit, format="h264"
        ).encode()
        self._writer.add_message(self._channels[topic], time_ns, message, time_ns, sequence=self.frames)
        self.frames += 1
        if time.monotonic() - self._flushed_at >= FLUSH_INTERVAL_S:
            self._writer.flush()
            self._flushed_at = time.monotonic()
            self._bytes = self._stream.tell()

    @property
    def size(self) -> int:
        """Bytes in the file as of its last flush (safe to read from any thread)."""
        return self._bytes

    def finish(self, end: dict[str, str]) -> None:
        """Add the ``session_end`` metadata, the summary and the footer; close the file."""
        try:
            self._writer.add_metadata("session_end", end)
            self._writer.finish()
        finally:
            self._stream.close()

    def abandon(self) -> None:
        """Close the file as it is (after a write error); the next start finishes it."""
        self._stream.close()
