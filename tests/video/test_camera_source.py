"""The camera source, on real FFmpeg sources: lavfi graphs, a looped file, a source that is not there."""

from __future__ import annotations

import os
from pathlib import Path

import av
import pytest
from support.polling import wait_until

from app.scheduling.thread_niceness import BACKGROUND_NICE
from app.video.camera_source import CameraSource
from app.video.source_spec import parse_source

SMALL = "lavfi:testsrc2=size=160x120:rate=30"


@pytest.fixture
def started():
    sources: list[CameraSource] = []

    def start(text: str, **options) -> CameraSource:
        source = CameraSource(parse_source(text), **options)
        source.start()
        sources.append(source)
        return source

    yield start
    for source in sources:
        source.stop()


def test_a_lavfi_graph_is_paced_at_its_frame_rate_never_early(started) -> None:
    source = started(SMALL, fps=30.0)
    frames = []
    previous = None
    while len(frames) < 20:
        previous = source.wait_newer(previous, timeout_s=5.0)
        assert previous is not None
        frames.append(previous)
    facts = source.facts()
    assert facts.status == "live" and facts.error is None and (facts.width, facts.height) == (160, 120)
    epoch = facts.paced_epoch_s
    assert epoch is not None and facts.nominal_fps == 30.0
    for captured in frames:
        # Frame k is released at epoch + k / fps at the earliest (a late one is late, never early).
        assert captured.wall_time_s >= epoch + captured.number / 30.0 - 0.002
    numbers = [c.number for c in frames]
    assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)
    # 20 frames at 30 fps cannot have come in less than 19 / 30 s.
    assert frames[-1].monotonic_s - frames[0].monotonic_s >= (numbers[-1] - numbers[0]) / 30.0 - 0.002


def test_frames_are_scaled_to_the_size_asked_and_carry_rtp_timestamps(started) -> None:
    source = started(SMALL, width=64, height=48)
    first = source.wait_newer(None, timeout_s=5.0)
    second = source.wait_newer(first, timeout_s=5.0)
    assert first is not None and second is not None
    assert (second.frame.width, second.frame.height) == (64, 48)
    assert second.frame.time_base.denominator == 90_000
    assert 0 < second.frame.pts - first.frame.pts < 2**31  # later, on the 90 kHz clock


def test_a_file_plays_in_a_loop(started, tmp_path: Path) -> None:
    path = tmp_path / "three-frames.mp4"
    with av.open(str(path), "w") as container:
        stream = container.add_stream("mpeg4", rate=30)
        stream.width, stream.height, stream.pix_fmt = 64, 48, "yuv420p"
        for _ in range(3):
            frame = av.VideoFrame(64, 48, "yuv420p")
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)
    source = started(str(path))
    wait_until(lambda: source.facts().frames >= 10)  # more frames than the file has: it looped
    assert source.facts().opens == 1 and source.facts().status == "live"


def test_a_source_that_cannot_be_opened_is_lost_with_its_reason_and_retried(started) -> None:
    source = started("rtsp://127.0.0.1:9/nothing")  # the discard port: nothing listens
    wait_until(lambda: source.facts().status == "lost")
    facts = source.facts()
    assert facts.error and facts.frames == 0 and facts.opens == 0
    wait_until(lambda: source.facts().attempts >= 2, 3.0)  # tried again after 0.5 s
    assert source.facts().error == facts.error and source.facts().status == "lost"


def test_a_graph_that_ends_is_lost_then_opened_again(started) -> None:
    source = started("lavfi:testsrc2=size=64x48:rate=30:duration=0.3")  # ends after 9 frames
    wait_until(lambda: source.facts().opens >= 2, 10.0)
    assert source.facts().frames >= 9


def test_the_capture_thread_yields_the_cpu_to_the_control_loop(started) -> None:
    source = started(SMALL)
    source.wait_newer(None, timeout_s=5.0)
    assert os.getpriority(os.PRIO_PROCESS, source._thread.native_id) == BACKGROUND_NICE
    assert os.getpriority(os.PRIO_PROCESS, 0) < BACKGROUND_NICE  # the rest of the process is not
