"""The benches' MJPEG camera on loopback (:mod:`app.bench.mjpeg_camera`), for the tests."""

from __future__ import annotations

from app.bench.mjpeg_camera import MjpegCamera

__all__ = ["MjpegCamera"]
