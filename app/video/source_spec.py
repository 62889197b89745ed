"""Where the camera's frames come from: an ``LCP_CAMERA_SOURCE`` value, checked.

Read by the settings (a value that names nothing is a settings error at start) and by
:mod:`app.video.camera_source`, which opens it; importing this module does not load FFmpeg.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

LIVE_SCHEMES = ("rtsp://", "rtsps://", "http://", "https://", "udp://", "tcp://", "srt://")

SourceKind = Literal["device", "stream", "file", "lavfi"]


class CameraSourceError(ValueError):
    """A camera source setting that names nothing FFmpeg can open."""


@dataclass(frozen=True)
class SourceSpec:
    """Where the frames come from and how FFmpeg opens it."""

    kind: SourceKind
    target: str  # the device, URL, file or lavfi graph
    paced: bool  # released at the frame rate (files and lavfi), not as they come

    @property
    def format(self) -> str | None:
        """FFmpeg's input format, when it cannot guess it (a device or a lavfi graph)."""
        return {"device": "v4l2", "lavfi": "lavfi"}.get(self.kind)


def parse_source(text: str) -> SourceSpec:
    """The :class:`SourceSpec` of an ``LCP_CAMERA_SOURCE`` value (never ``none``).

    Raises:
        CameraSourceError: an empty value, a lavfi graph without a graph, a control
            character, or a file that does not exist.
    """
    text = text.strip()
    if not text or any(ord(c) < 32 for c in text):
        raise CameraSourceError("the camera source is empty or holds control characters")
    if text.startswith("lavfi:"):
        graph = text.removeprefix("lavfi:").strip()
        if not graph:
            raise CameraSourceError("lavfi: needs a filter graph, e.g. lavfi:testsrc2=size=640x480:rate=30")
        return SourceSpec("lavfi", graph, paced=True)
    if text.startswith("/dev/"):
        return SourceSpec("device", text, paced=False)
    if text.lower().startswith(LIVE_SCHEMES):
        return SourceSpec("stream", text, paced=False)
    if "://" in text:
        raise CameraSourceError(f"unknown scheme in camera source {text!r}")
    if not Path(text).is_file():
        raise CameraSourceError(f"the camera source file {text!r} does not exist")
    return SourceSpec("file", text, paced=True)
