"""A finished session recording read back for playback: the robots' motion and the events.

:func:`read_session` reads the ticks (``/control/tick``) thinned to at most one every
``min_interval_s`` (a scene draws at 30 Hz; an hour at 250 Hz would otherwise hold 900 000
of them), every event (``/events``, ``foxglove.Log``), the session's metadata and the
attachments the recording carries so that it stands alone (``cell.toml`` and the URDFs).
Times are seconds since the first tick, from the messages' log times. A file that is not a
finished recording (corrupt, truncated, no ticks) is a :class:`SessionReadError`.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import orjson
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory

from app.recording import topics

MIN_INTERVAL_S = 1.0 / 60.0  # [s] ticks closer than this to the last kept one are skipped
CELL_FILES = ("cell.toml", "floor_robot.urdf", "gantry_robot.urdf", "process_structure.urdf")
LEVEL_NAMES = {1: "debug", 2: "info", 3: "warning", 4: "error", 5: "fatal"}  # foxglove.LogLevel


class SessionReadError(Exception):
    """The file is not a recording that can be played back (corrupt, truncated, no ticks)."""


@dataclass(frozen=True)
class RecordedTick:
    """What the scene draws of one control tick (lengths in m, angles in rad)."""

    time_s: float  # [s] since the session's first tick
    mode: str  # running, halted or estop
    halt_reason: str | None
    tool: str
    fr_q: np.ndarray  # the FR's joints, in its URDF's actuated order [rad]
    gr_q: np.ndarray  # the GR's joints: gantry x, y, z [m], then A1..A6 [rad]
    tool_position: np.ndarray  # [m] world
    zoom_commanded: float  # [m]
    zoom_measured: float  # [m]
    learned_offset: float  # [m]
    visible: bool  # the line of sight to the tool is clear


@dataclass(frozen=True)
class RecordedEvent:
    """One ``foxglove.Log`` event of the session."""

    time_s: float  # [s] since the session's first tick
    level: str  # info, warning, error
    text: str


@dataclass
class RecordedSession:
    """A session recording as the playback needs it."""

    path: Path
    metadata: dict[str, str]
    ticks: list[RecordedTick]
    events: list[RecordedEvent]
    attachments: dict[str, bytes] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        """[s] from the first tick kept to the last."""
        return self.ticks[-1].time_s

    def tick_at(self, time_s: float) -> RecordedTick:
        """The last tick at or before ``time_s`` (the first for earlier times)."""
        index = bisect.bisect_right(self._times, time_s) - 1
        return self.ticks[max(index, 0)]

    def events_until(self, time_s: float) -> list[RecordedEvent]:
        """The events at or before ``time_s``, oldest first."""
        return self.events[: bisect.bisect_right(self._event_times, time_s)]

    def write_cell_files(self, folder: Path) -> Path:
        """Write the recorded ``cell.toml`` and URDFs into ``folder``; the cell file's path.

        Raises:
            SessionReadError: the recording does not carry them all.
        """
        missing = [name for name in CELL_FILES if name not in self.attachments]
        if missing:
            raise SessionReadError(f"{self.path} does not carry the cell's files {missing}")
        for name in CELL_FILES:
            (folder / name).write_bytes(self.attachments[name])
        return folder / "cell.toml"

    def __post_init__(self) -> None:
        self._times = [tick.time_s for tick in self.ticks]
        self._event_times = [event.time_s for event in self.events]


class _JsonDecoders(McapDecoderFactory):
    """Decodes the recording's JSON messages (ticks, inputs, corrections)."""

    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Any:
        """``orjson.loads`` for JSON messages; None (not ours) for the others."""
        return orjson.loads if message_encoding == "json" else None


def _vector(value: Any, what: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim != 1 or not np.all(np.isfinite(array)):
        raise ValueError(f"{what} is not a vector of finite numbers")
    return array


def _tick(time_s: float, data: dict[str, Any]) -> RecordedTick:
    zoom = data["zoom"]
    return RecordedTick(
        time_s=time_s,
        mode=str(data["mode"]),
        halt_reason=data.get("halt_reason"),
        tool=str(data["tool"]),
        fr_q=_vector(data["fr"]["q"], "fr.q"),
        gr_q=_vector(data["gr"]["q"], "gr.q"),
        tool_position=_vector(data["tool_position"], "tool_position"),
        zoom_commanded=float(zoom["commanded"]),
        zoom_measured=float(zoom["measured"]),
        learned_offset=float(zoom["learned_offset"]),
        visible=bool(data["visibility"]["visible"]),
    )


def read_session(path: Path, min_interval_s: float = MIN_INTERVAL_S) -> RecordedSession:
    """Read a finished recording's ticks (thinned), events, metadata and attachments.

    Raises:
        SessionReadError: not a finished recording, or one without ticks.
    """
    ticks: list[RecordedTick] = []
    events: list[tuple[int, str, str]] = []
    first_ns: int | None = None
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory(), _JsonDecoders()])
            if reader.get_summary() is None:
                raise SessionReadError(f"{path} has no summary: not a finished recording")
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            attachments = {a.name: a.data for a in reader.iter_attachments()}
            for _, channel, message, decoded in reader.iter_decoded_messages(
                topics=[topics.TICKS, topics.EVENTS], log_time_order=True
            ):
                if channel.topic == topics.EVENTS:
                    events.append((message.log_time, LEVEL_NAMES.get(decoded.level, "info"), decoded.message))
                    continue
                first_ns = message.log_time if first_ns is None else first_ns
                time_s = (message.log_time - first_ns) * 1e-9
                if ticks and time_s - ticks[-1].time_s < min_interval_s:
                    continue
                ticks.append(_tick(time_s, decoded))
    except SessionReadError:
        raise
    except (OSError, McapError, ValueError, KeyError, TypeError, EOFError) as error:
        raise SessionReadError(f"cannot read {path}: {type(error).__name__}: {error}") from None
    except Exception as error:  # a corrupt file can fail anywhere in the decoders
        raise SessionReadError(f"cannot read {path}: {type(error).__name__}: {error}") from None
    if first_ns is None:
        raise SessionReadError(f"{path} holds no control ticks")
    return RecordedSession(
        path=path,
        metadata={**metadata.get("session", {}), **metadata.get("session_end", {})},
        ticks=ticks,
        events=[RecordedEvent((t - first_ns) * 1e-9, level, text) for t, level, text in events],
        attachments=attachments,
    )
