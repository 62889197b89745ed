"""The recordings' folder and the recorder without a server: ids that are never paths,
files a crash cut anywhere finished at the next start, retention, and a folder that
cannot be written (recording stops with a reason, the loop goes on)."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

from app.control import CellController
from app.drivers.simulated_servo import simulated_drivers
from app.learning import PreferenceMemory
from app.loop.control_loop import ControlLoop
from app.loop.learning_camera import LearningCamera, ZoomParameters
from app.loop.safety import SafetySupervisor
from app.recording import topics
from app.recording.recordings_folder import (
    enforce_retention,
    finish_unfinished,
    is_finished,
    list_recordings,
    new_recording_id,
    recording_path,
)
from app.recording.session_file import SessionFile
from app.recording.session_recorder import SessionRecorder


def _recording(folder: Path, messages: int = 500, *, finish: bool = True, operator: str = "ada") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{new_recording_id()}.mcap"
    session = SessionFile(
        path, {"operator": operator, "tool": "gripper", "start": "2026-12-23T00:00:00+00:00"}, {}
    )
    for k in range(messages):
        session.write(topics.TICKS, 1_000_000_000 * k, b'{"tick": %d, "padding": "%s"}' % (k, b"x" * 200))
        if k % 100 == 99:
            session._writer.flush()  # chunks as the recorder writes them, one a second
    if finish:
        session.finish({"end": "2026-12-23T00:10:00+00:00", "ended_by": "control released"})
    else:
        session._writer.flush()
        session.abandon()
    return path


def test_an_id_is_never_a_path(tmp_path: Path) -> None:
    path = _recording(tmp_path)
    assert recording_path(tmp_path, path.stem) == path
    (tmp_path / "secret.mcap").write_bytes(b"not a recording")
    for bad in ("../" + path.stem, "/etc/passwd", "secret", path.name, "", f"{path.stem}/..", "x" * 80):
        assert recording_path(tmp_path, bad) is None, bad


def test_the_listing_reads_each_recording(tmp_path: Path) -> None:
    finished = _recording(tmp_path, operator="ada")
    open_one = _recording(tmp_path, operator="bob", finish=False)
    listed = {info.id: info for info in list_recordings(tmp_path)}
    assert listed[finished.stem].operator == "ada" and listed[finished.stem].finished
    assert listed[finished.stem].end == "2026-12-23T00:10:00+00:00"
    assert listed[open_one.stem].operator == "bob" and not listed[open_one.stem].finished
    assert listed[open_one.stem].end is None


@pytest.mark.parametrize("share", [0.0, 0.01, 0.3, 0.5, 0.77, 0.99])
def test_a_file_cut_anywhere_is_finished_with_what_it_holds(tmp_path: Path, share: float) -> None:
    whole = _recording(tmp_path / "whole", finish=False).read_bytes()
    folder = tmp_path / "recordings"
    folder.mkdir()
    cut = folder / f"{new_recording_id()}.mcap"
    cut.write_bytes(whole[: int(len(whole) * share)])
    assert finish_unfinished(folder) == [cut.stem]
    assert is_finished(cut)
    with open(cut, "rb") as stream:
        reader = make_reader(stream)
        ticks = [message.log_time for _, _, message in reader.iter_messages()]
        ended = {m.name: dict(m.metadata) for m in reader.iter_metadata()}["session_end"]
    assert ticks == sorted(ticks) and len(ticks) <= 500
    if share > 0.5:
        assert len(ticks) >= 100  # the flushed chunks are kept
    assert ended["ended_by"].startswith("interrupted")
    assert finish_unfinished(folder) == []  # finished once


def test_retention_deletes_the_oldest_first_and_never_the_open_one(tmp_path: Path) -> None:
    paths = [_recording(tmp_path, 300) for _ in range(4)]
    size = paths[0].stat().st_size
    deleted = enforce_retention(tmp_path, max_bytes=2.5 * size, max_days=None, keep=paths[0])
    assert deleted == [paths[1].stem, paths[2].stem]
    assert [p.exists() for p in paths] == [True, False, False, True]
    old = time.time() - 3 * 86400
    os.utime(paths[3], (old, old))
    assert enforce_retention(tmp_path, max_bytes=1e12, max_days=2.0, keep=paths[0]) == [paths[3].stem]
    assert paths[0].exists()


def test_a_folder_that_cannot_be_written_stops_the_recording_not_the_loop(tmp_path: Path, cell) -> None:
    blocked = tmp_path / "recordings"
    blocked.write_text("a file where the folder should be")
    fr, gr = simulated_drivers(cell, 0.01)
    camera = LearningCamera(CellController(cell, fr, gr, 0.01), PreferenceMemory(), ZoomParameters())
    loop = ControlLoop(camera, SafetySupervisor(0.1, 100), 100.0, "ada", "laser_vibrometer")
    recorder = SessionRecorder(blocked, cell, 0.01, metadata={}, attachments={}, max_bytes=1e9, max_days=None)
    recorder.start()
    loop.add_tick_listener(recorder.tick)
    recorder.begin()
    for _ in range(20):
        loop._tick()
    deadline = time.monotonic() + 5
    while recorder.facts().error is None and time.monotonic() < deadline:
        time.sleep(0.01)
    facts = recorder.facts()
    assert facts.file is None and facts.error is not None and "recording stopped" in facts.error
    loop._tick()  # the loop goes on
    assert loop.snapshot.tick == 21
    recorder.stop()


def _video_of(folder: Path, session: Path, size: int) -> Path:
    video = folder / "video" / session.name
    video.parent.mkdir(exist_ok=True)
    video.write_bytes(b"\0" * size)
    return video


def test_a_sessions_camera_video_is_listed_with_it(tmp_path: Path) -> None:
    with_video, without = _recording(tmp_path), _recording(tmp_path)
    _video_of(tmp_path, with_video, 12345)
    listed = {info.id: info for info in list_recordings(tmp_path)}
    assert listed[with_video.stem].video_bytes == 12345 and listed[without.stem].video_bytes is None


def test_retention_counts_a_sessions_video_and_deletes_it_with_the_session(tmp_path: Path) -> None:
    old, new = _recording(tmp_path), _recording(tmp_path)
    old_video, new_video = _video_of(tmp_path, old, 200_000), _video_of(tmp_path, new, 10)
    sizes = old.stat().st_size + new.stat().st_size
    # The two sessions alone would fit; with the old one's video they do not.
    assert enforce_retention(tmp_path, max_bytes=sizes + 100_000, max_days=None) == [old.stem]
    assert not old.exists() and not old_video.exists()
    assert new.exists() and new_video.exists()


def test_a_video_whose_session_is_gone_goes_too_but_never_the_open_ones(tmp_path: Path) -> None:
    kept = _recording(tmp_path)
    orphan = tmp_path / "video" / f"{new_recording_id()}.mcap"
    _video_of(tmp_path, kept, 10)
    orphan.write_bytes(b"\0")
    enforce_retention(tmp_path, max_bytes=1e12, max_days=None, keep=kept)
    assert not orphan.exists() and (tmp_path / "video" / kept.name).exists()
