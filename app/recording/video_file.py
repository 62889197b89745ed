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

from pathlib import Path

from foxglove.messages import CompressedVideo

from app.recording.recordings_folder import VIDEO_FOLDER
from app.recording.session_file import SessionFile
from app.recording.topics import foxglove_topic, timestamp

VIDEO_TOPIC = "/camera/video"  # the camera, or a stereo camera's left eye
RIGHT_VIDEO_TOPIC = "/camera/right/video"  # a stereo camera's right eye
CAMERA_FRAME = "camera"  # the FR's camera frame in the session's /tf


def video_path(folder: Path, recording_id: str) -> Path:
    """Where the video of the recording ``recording_id`` is (or would be)."""
    return folder / VIDEO_FOLDER / f"{recording_id}.mcap"


class VideoFile(SessionFile):
    """One session's video file as it is written (by the video recorder's thread only)."""

    def __init__(self, path: Path, metadata: dict[str, str], *, stereo: bool = False) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        names = (VIDEO_TOPIC, RIGHT_VIDEO_TOPIC) if stereo else (VIDEO_TOPIC,)
        super().__init__(path, metadata, {}, topics=tuple(foxglove_topic(n, CompressedVideo) for n in names))
        self.frames = 0

    def write_frame(self, time_ns: int, access_unit: bytes, topic: str = VIDEO_TOPIC) -> None:
        """Add one frame (``access_unit``: H.264, Annex B) captured at ``time_ns`` [ns, Unix]
        to ``topic`` (the right eye's: :data:`RIGHT_VIDEO_TOPIC`); flushes once a second."""
        message = CompressedVideo(
            timestamp=timestamp(time_ns), frame_id=CAMERA_FRAME, data=access_unit, format="h264"
        ).encode()
        self.write(topic, time_ns, message)
        self.frames += 1
        self.flush_if_due()
