"""Reading a finished recording back for playback: ticks thinned, events, the cell's files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.recorded_session import EVENTS, PERIOD_S, TICKS, joints_at, write_recording

from app.kinematics.cell_description import load_cell_description
from app.recording.session_reader import SessionReadError, read_session


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_recording(tmp_path_factory.mktemp("reader") / "session.mcap")


def test_ticks_are_thinned_to_the_least_interval_and_keep_the_recorded_joints(recording) -> None:
    session = read_session(recording, min_interval_s=0.025)
    times = np.array([tick.time_s for tick in session.ticks])
    assert times[0] == 0.0
    assert np.all(np.diff(times) >= 0.025 - 1e-9)
    assert len(session.ticks) == pytest.approx(TICKS * PERIOD_S / 0.03, abs=2)  # every third
    assert session.duration_s == pytest.approx((TICKS - 1) * PERIOD_S, abs=0.03)
    for tick in session.ticks:
        fr, gr = joints_at(tick.time_s)
        np.testing.assert_allclose(tick.fr_q, fr, atol=1e-9)
        np.testing.assert_allclose(tick.gr_q, gr, atol=1e-9)
    assert read_session(recording, min_interval_s=0.0).ticks.__len__() == TICKS


def test_the_tick_at_a_time_is_the_last_one_before_it(recording) -> None:
    session = read_session(recording, min_interval_s=0.0)
    assert session.tick_at(-5.0).time_s == 0.0
    assert session.tick_at(0.555).time_s == pytest.approx(0.55, abs=1e-6)
    assert session.tick_at(0.555).mode == "halted"
    assert session.tick_at(0.555).halt_reason == "deadman released"
    assert session.tick_at(1e9) is session.ticks[-1]


def test_events_keep_their_times_levels_and_texts_in_order(recording) -> None:
    session = read_session(recording)
    assert [(round(e.time_s, 6), e.level, e.text) for e in session.events] == [
        (at, level, text) for at, level, text in EVENTS
    ]
    assert [e.text for e in session.events_until(1.2)] == [EVENTS[0][2], EVENTS[1][2]]
    assert session.events_until(0.1) == []


def test_the_metadata_joins_the_start_and_the_end(recording) -> None:
    meta = read_session(recording).metadata
    assert (meta["operator"], meta["tool"], meta["ended_by"]) == (
        "alice",
        "inspection_probe",
        "control released",
    )


def test_the_recorded_cell_files_make_the_cell(recording, tmp_path) -> None:
    cell_file = read_session(recording).write_cell_files(tmp_path)
    recorded, packaged = load_cell_description(cell_file), load_cell_description()
    assert recorded.fr_urdf.parent == tmp_path
    assert recorded.fr_urdf.read_bytes() == packaged.fr_urdf.read_bytes()
    assert recorded.tools == packaged.tools


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty", "no ticks"])
def test_a_file_that_is_not_a_playable_recording_is_a_clear_error(recording, tmp_path, damage) -> None:
    path = tmp_path / "bad.mcap"
    data = recording.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 40)
    elif damage == "empty":
        path.write_bytes(b"")
    else:
        write_recording(path, ticks=0)
    with pytest.raises(SessionReadError, match=r"bad\.mcap"):
        read_session(path)


def test_a_missing_file_is_a_clear_error(tmp_path) -> None:
    with pytest.raises(SessionReadError, match="cannot read"):
        read_session(tmp_path / "nothing.mcap")
