"""Glass-to-glass latency and displayed frame rate of the camera video, read from the pixels.

The service serves :data:`NUMBERED_SOURCE`, an FFmpeg lavfi graph whose frame ``N`` shows
``N`` in binary as 16 black or white bars across the picture; a lavfi source is paced, so
the service releases frame ``N`` at ``paced_epoch_ms + N × 1000 / fps`` (``GET
/api/video``). In the console page, every frame the ``<video>`` displays
(``requestVideoFrameCallback``) is drawn to a canvas, its bars are read back to ``N``, and
its display time is kept on the wall clock. Latency = display time − release time: the
capture (here, the release), the encoding, the network, the decoding and the display, all
on this machine's one clock. Used by ``bench video`` and the browser test.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import httpx
import numpy as np

BARS = 16  # bits of the frame number shown
WIDTH, HEIGHT, FPS = 640, 480, 30


def numbered_source(width: int = WIDTH, height: int = HEIGHT, fps: int = FPS) -> str:
    """The lavfi graph of frames showing their number in ``BARS`` bars, ``width``×``height``."""
    bits = "if(mod(trunc(N/pow(2,X)),2),235,16)"
    return (
        f"lavfi:color=c=black:s={BARS}x2:r={fps},format=gray,geq=lum='{bits}',"
        f"scale={width}:{height}:flags=neighbor,format=yuv420p"
    )


NUMBERED_SOURCE = numbered_source()

# In the page: read each displayed frame's number from its bars, with its display time.
WATCH_FRAMES = """
(bars) => {
  const video = document.getElementById("camera-video");
  const canvas = document.createElement("canvas");
  canvas.width = video.videoWidth || 640;
  canvas.height = 1;
  const context = canvas.getContext("2d", { willReadFrequently: true });
  window.__frames = [];
  const onFrame = (now, metadata) => {
    const width = video.videoWidth, height = video.videoHeight;
    if (canvas.width !== width) canvas.width = width;
    context.drawImage(video, 0, Math.floor(height / 2), width, 1, 0, 0, width, 1);
    const row = context.getImageData(0, 0, width, 1).data;
    let number = 0;
    for (let bit = 0; bit < bars; bit += 1) {
      const x = Math.floor((bit + 0.5) * width / bars);
      if (row[4 * x] > 128) number += 2 ** bit;
    }
    window.__frames.push([number, performance.timeOrigin + metadata.expectedDisplayTime,
                          metadata.presentedFrames]);
    video.requestVideoFrameCallback(onFrame);
  };
  video.requestVideoFrameCallback(onFrame);
}
"""


@dataclass(frozen=True)
class VideoFigures:
    """What the page displayed, measured."""

    width: int
    height: int
    fps_source: float
    fps_displayed: float
    latency_p50_ms: float
    latency_p99_ms: float
    frames: int
    frames_skipped: int  # numbers never displayed between the first and the last shown

    def as_json(self) -> dict[str, Any]:
        """The figures as ``bench video --json`` prints them."""
        return dict(self.__dict__)


def start_watching(page: Any) -> None:
    """Start reading the displayed frames' numbers in ``page`` (the console, video playing)."""
    page.evaluate(WATCH_FRAMES, BARS)


def collect(
    page: Any, status: dict[str, Any], released_ms: Callable[[int], float | None] | None = None
) -> VideoFigures:
    """The figures of the frames displayed since :func:`start_watching`; ``status`` is
    ``GET /api/video``'s answer. ``released_ms(n)`` [ms, Unix] is when frame ``n`` left its
    source (default: a paced source's ``paced_epoch_ms + n × 1000 / fps``); frames it does
    not know are left out."""
    shown = page.evaluate("window.__frames")
    if len(shown) < 2:
        raise RuntimeError(f"the page displayed {len(shown)} frames")
    fps = status["nominal_fps"]
    if released_ms is None:
        epoch = status["paced_epoch_ms"]

        def released_ms(number: int) -> float | None:
            return epoch + number * 1000.0 / fps

    timed = [(n, t, released_ms(n)) for n, t, _ in shown]
    timed = [(n, t, r) for n, t, r in timed if r is not None]
    if len(timed) < 2:
        raise RuntimeError("the source knows the release of none of the frames displayed")
    numbers = np.array([n for n, _, _ in timed], dtype=float)
    displayed_at = np.array([t for _, t, _ in timed], dtype=float)
    latency = displayed_at - np.array([r for _, _, r in timed], dtype=float)
    span_s = (displayed_at[-1] - displayed_at[0]) / 1000.0
    distinct = len(set(numbers.tolist()))
    return VideoFigures(
        width=int(status["width"]),
        height=int(status["height"]),
        fps_source=float(fps),
        fps_displayed=(distinct - 1) / span_s if span_s > 0 else 0.0,
        latency_p50_ms=float(np.percentile(latency, 50)),
        latency_p99_ms=float(np.percentile(latency, 99)),
        frames=len(timed),
        frames_skipped=int(numbers.max() - numbers.min() + 1 - distinct),
    )


def video_status(base_url: str, token: str) -> dict[str, Any]:
    """``GET /api/video`` with the session ``token``."""
    answer = httpx.get(base_url + "/api/video", headers={"Authorization": f"Bearer {token}"}, timeout=10)
    answer.raise_for_status()
    return answer.json()
