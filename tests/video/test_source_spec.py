"""``LCP_CAMERA_SOURCE``: what each value names, and the values that name nothing."""

from __future__ import annotations

import pytest

from app.settings import Settings
from app.video.source_spec import CameraSourceError, parse_source


@pytest.mark.parametrize(
    "text, kind, target, paced",
    [
        ("lavfi:testsrc2=size=640x480:rate=30", "lavfi", "testsrc2=size=640x480:rate=30", True),
        ("/dev/video0", "device", "/dev/video0", False),
        ("rtsp://10.0.0.7:554/stream1", "stream", "rtsp://10.0.0.7:554/stream1", False),
        ("http://camera.plant/mjpg/video.mjpg", "stream", "http://camera.plant/mjpg/video.mjpg", False),
    ],
)
def test_each_kind_of_source_is_named_by_its_value(text, kind, target, paced) -> None:
    spec = parse_source(text)
    assert (spec.kind, spec.target, spec.paced) == (kind, target, paced)


def test_a_file_that_exists_is_a_paced_looped_source(tmp_path) -> None:
    video = tmp_path / "rehearsal.mp4"
    video.write_bytes(b"\0")
    spec = parse_source(str(video))
    assert (spec.kind, spec.paced, spec.format) == ("file", True, None)
    assert parse_source("lavfi:testsrc").format == "lavfi" and parse_source("/dev/video2").format == "v4l2"


@pytest.mark.parametrize(
    "text, says",
    [
        ("", "empty"),
        ("lavfi:", "needs a filter graph"),
        ("ftp://camera/x", "unknown scheme"),
        ("/nowhere/rehearsal.mp4", "does not exist"),
        ("rtsp://cam\n/x", "control characters"),
    ],
)
def test_a_value_that_names_nothing_is_refused(text, says) -> None:
    with pytest.raises(CameraSourceError, match=says):
        parse_source(text)


def test_the_settings_refuse_a_camera_source_that_names_nothing(tmp_path) -> None:
    assert Settings(data_dir=tmp_path).camera_source == "none"
    with pytest.raises(ValueError, match="does not exist"):
        Settings(data_dir=tmp_path, camera_source="/nowhere/rehearsal.mp4")
    with pytest.raises(ValueError, match="go together"):
        Settings(data_dir=tmp_path, camera_width=640)
    with pytest.raises(ValueError, match="stun:"):
        Settings(data_dir=tmp_path, ice_servers=[{"urls": "http://stun.plant"}])
    with pytest.raises(ValueError, match="urls, username and credential only"):
        Settings(data_dir=tmp_path, ice_servers=[{"urls": "stun:s:3478", "token": "x"}])
