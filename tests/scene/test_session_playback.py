"""A recorded session played back in a viser scene: the robots as recorded, the clock, the GUI."""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from support.recorded_session import EVENTS, joints_at, write_recording

from app.recording.session_reader import RecordedSession, read_session
from app.scene.session_playback import PlaybackError, SessionPlayback


class FakeClock:
    """A wall clock the test moves."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory) -> RecordedSession:
    return read_session(write_recording(tmp_path_factory.mktemp("playback") / "session.mcap"))


@pytest.fixture
def playback(session: RecordedSession) -> Iterator[tuple[SessionPlayback, FakeClock]]:
    clock = FakeClock()
    running = SessionPlayback(session, speed=2.0, clock=clock)
    running.start()
    running.play()  # as the first browser's connection does
    yield running, clock
    running.stop()


def _assert_drawn_at(playback: SessionPlayback, time_s: float) -> None:
    tick = playback.session.tick_at(time_s)
    assert playback.drawn is tick
    fr, gr = joints_at(tick.time_s)
    np.testing.assert_allclose(playback.fr.q, fr, atol=1e-9)
    np.testing.assert_allclose(playback.gr.q, gr, atol=1e-9)


def test_it_waits_at_the_first_tick_for_a_browser_and_serves_the_scene(session) -> None:
    clock = FakeClock()
    running = SessionPlayback(session, clock=clock)
    running.start()
    try:
        clock.now += 5.0
        running.step()
        assert running.position_s == 0.0 and not running.playing  # nobody watching yet
        _assert_drawn_at(running, 0.0)
        page = httpx.get(f"http://127.0.0.1:{running.port}/", timeout=10.0)
        assert page.status_code == 200 and "<html" in page.text.lower()
        running._on_first_client(None)  # viser's callback when a browser connects
        clock.now += 0.5
        running.step()
        assert running.playing and running.position_s == pytest.approx(0.5)
    finally:
        running.stop()


def test_it_plays_at_its_speed_and_shows_the_tick_and_the_events_of_the_time(playback) -> None:
    running, clock = playback
    clock.now += 0.3  # 0.6 s of the session at 2×: halted since 0.5 s
    running.step()
    assert running.position_s == pytest.approx(0.6)
    _assert_drawn_at(running, 0.6)
    assert "halted (deadman released)" in running._readout.content
    assert "blocked" in running._readout.content
    assert EVENTS[0][2] in running._events.content and EVENTS[1][2] not in running._events.content
    assert running._slider.value == pytest.approx(0.6)
    # The GR's gantry moved the tool body with it: the drawn mount follows the recorded run.
    start_x = running.gr.world_transform("tool")[0, 3]
    clock.now += 0.4
    running.step()
    assert running.gr.world_transform("tool")[0, 3] - start_x == pytest.approx(0.8 * 0.2 / 1.99, abs=0.02)


def test_it_stops_at_the_end_and_plays_again_from_the_start(playback) -> None:
    running, clock = playback
    clock.now += 60.0
    running.step()
    assert running.position_s == running.session.duration_s and not running.playing
    assert running._play.label == "Play"
    _assert_drawn_at(running, running.session.duration_s)
    running.play()
    running.step()
    assert running.position_s == 0.0 and running.playing


def test_pause_holds_the_time_and_a_speed_change_keeps_the_position(playback) -> None:
    running, clock = playback
    clock.now += 0.25
    running.pause()  # at 0.5 s
    clock.now += 10.0
    running.step()
    assert running.position_s == pytest.approx(0.5)
    running.play()
    clock.now += 0.1
    running.set_speed(10.0)  # 0.2 s more at 2×, then 10×
    clock.now += 0.1
    running.step()
    assert running.position_s == pytest.approx(0.5 + 0.2 + 1.0)


def test_scrubbing_back_redraws_the_earlier_tick_and_starts_the_trail_afresh(playback) -> None:
    running, clock = playback
    for _ in range(8):
        clock.now += 0.1
        running.step()
    assert len(running.trail) > 5
    running._slider.value = 0.2  # as a reviewer's drag sets it
    running.step()
    _assert_drawn_at(running, 0.2)
    assert len(running.trail) == 1


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.20", "example.org"])
def test_it_listens_on_loopback_only(session, host) -> None:
    with pytest.raises(PlaybackError, match="loopback"):
        SessionPlayback(session, host=host)


@pytest.mark.parametrize("speed", [0.0, -1.0, math.nan, math.inf, 1e6])
def test_a_speed_out_of_range_is_refused(session, speed) -> None:
    with pytest.raises(PlaybackError, match="speed"):
        SessionPlayback(session, speed=speed)


def test_a_recording_without_the_cells_files_is_refused(tmp_path: Path, session) -> None:
    bare = RecordedSession(session.path, session.metadata, session.ticks, session.events, attachments={})
    with pytest.raises(Exception, match="cell's files"):
        SessionPlayback(bare)
