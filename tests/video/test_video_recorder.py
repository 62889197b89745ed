"""The session's camera video: written beside the session recording as foxglove.CompressedVideo
(H.264, Annex B, decodable from its keyframes), finished when the session ends, and a write
that fails stops only the video file."""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import av
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from support.polling import wait_until

from app.recording.recordings_folder import finish_unfinished, is_finished
from app.recording.video_file import RIGHT_VIDEO_TOPIC, VIDEO_TOPIC, VideoFile, video_path
from app.video.camera_source import CameraSource
from app.video.source_spec import parse_source
from app.video.video_recorder import VideoRecorder

RECORDING = "20261223T120000-000000-0123abcd"


@pytest.fixture
def source():
    camera = CameraSource(parse_source("lavfi:testsrc2=size=160x120:rate=30"), fps=30.0)
    camera.start()
    yield camera
    camera.stop()


def _read(path: Path) -> tuple[list, dict]:
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        messages = [(channel.topic, decoded) for _, channel, _, decoded in reader.iter_decoded_messages()]
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return messages, metadata


def test_a_sessions_video_is_h264_frames_decodable_from_the_first(source, tmp_path) -> None:
    recorder = VideoRecorder(source, tmp_path, fps=30.0)
    recorder.start()
    try:
        wait_until(lambda: source.facts().frames > 0)
        recorder.follow(RECORDING)
        wait_until(lambda: recorder.facts().frames >= 45)
        assert recorder.facts().recording == RECORDING and recorder.facts().error is None
        recorder.follow(None)
        wait_until(lambda: recorder.facts().recording is None)
    finally:
        recorder.stop()
    path = video_path(tmp_path, RECORDING)
    assert is_finished(path)
    messages, metadata = _read(path)
    assert {topic for topic, _ in messages} == {VIDEO_TOPIC}
    videos = [decoded for _, decoded in messages]
    assert len(videos) >= 45 and {(v.format, v.frame_id) for v in videos} == {("h264", "camera")}
    stamps = [v.timestamp.seconds * 10**9 + v.timestamp.nanos for v in videos]
    assert stamps == sorted(stamps)
    decoder = av.CodecContext.create("h264", "r")
    decoded = [frame for v in videos for frame in decoder.decode(av.Packet(v.data))]
    assert len(decoded) == len(videos) and (decoded[0].width, decoded[0].height) == (160, 120)
    assert decoded[0].key_frame  # the file starts at a keyframe
    assert metadata["session"]["recording"] == RECORDING
    assert metadata["session_end"]["ended_by"] == "the session's recording ended"


def test_each_keyframe_carries_its_parameter_sets_once_a_second(source, tmp_path) -> None:
    recorder = VideoRecorder(source, tmp_path, fps=30.0)
    recorder.start()
    try:
        recorder.follow(RECORDING)
        wait_until(lambda: recorder.facts().frames >= 70)
        recorder.follow(None)
        wait_until(lambda: recorder.facts().recording is None)
    finally:
        recorder.stop()
    videos = [decoded for _, decoded in _read(video_path(tmp_path, RECORDING))[0]]
    # An Annex B access unit with an SPS (NAL type 7) starts a keyframe: Foxglove can seek there.
    with_sps = [
        i for i, v in enumerate(videos) if b"\x00\x00\x01\x67" in v.data or b"\x00\x00\x00\x01\x67" in v.data
    ]
    assert with_sps[0] == 0 and len(with_sps) >= 2
    assert all(b - a == 30 for a, b in itertools.pairwise(with_sps))


def test_a_write_that_fails_stops_the_video_file_and_the_next_session_tries_again(source, tmp_path) -> None:
    blocker = tmp_path / "video"
    blocker.write_text("a file where the video folder should be")
    recorder = VideoRecorder(source, tmp_path, fps=30.0)
    recorder.start()
    try:
        recorder.follow(RECORDING)
        wait_until(lambda: recorder.facts().error is not None)
        assert recorder.facts().recording is None
        blocker.unlink()
        recorder.follow(None)
        time.sleep(0.3)
        recorder.follow("20261223T120001-000000-0123abce")
        wait_until(lambda: recorder.facts().frames > 5)
        assert recorder.facts().error is None
    finally:
        recorder.stop()


def test_a_video_file_a_crash_left_open_is_finished_at_the_next_start(tmp_path) -> None:
    path = video_path(tmp_path, RECORDING)
    file = VideoFile(path, {"recording": RECORDING})
    for index in range(10):  # access units as the encoder would hand them over
        file.write_frame(10**18 + index * 33_000_000, b"\x00\x00\x00\x01\x65" + bytes([index]) * 50)
    file._writer.flush()  # what the last flush had written when the process died
    file.abandon()
    assert not is_finished(path)
    assert finish_unfinished(tmp_path / "video") == [RECORDING]
    messages, metadata = _read(path)
    assert len(messages) >= 1 and metadata["session_end"]["ended_by"].startswith("interrupted")


def test_a_stereo_cameras_eyes_are_two_channels_of_the_one_file(source, tmp_path) -> None:
    right = CameraSource(parse_source("lavfi:testsrc2=size=96x64:rate=30"), fps=30.0)
    right.start()
    recorder = VideoRecorder(source, tmp_path, fps=30.0, right=right)
    recorder.start()
    try:
        recorder.follow(RECORDING)
        wait_until(lambda: recorder.facts().frames >= 60)
        recorder.follow(None)
        wait_until(lambda: recorder.facts().recording is None)
    finally:
        recorder.stop()
        right.stop()
    messages, metadata = _read(video_path(tmp_path, RECORDING))
    by_topic: dict[str, list] = {}
    for topic, decoded in messages:
        by_topic.setdefault(topic, []).append(decoded)
    assert set(by_topic) == {VIDEO_TOPIC, RIGHT_VIDEO_TOPIC} and metadata["session"]["stereo"] == "true"
    for topic, size in ((VIDEO_TOPIC, (160, 120)), (RIGHT_VIDEO_TOPIC, (96, 64))):
        decoder = av.CodecContext.create("h264", "r")
        frames = [f for v in by_topic[topic] for f in decoder.decode(av.Packet(v.data))]
        assert len(frames) >= 20 and {(f.width, f.height) for f in frames} == {size}
