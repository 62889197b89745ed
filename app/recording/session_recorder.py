"""Records each control session to its own MCAP file, off the control loop.

A session runs from a console taking control to its release (or the service stopping).
The loop's thread hands every tick's snapshot to :meth:`SessionRecorder.tick`, a
``put_nowait`` into a bounded queue, and returns: when the queue is full the sample is
dropped and counted, a tick never waits. The control core hands the inputs it receives
and the events it carries out (e-stops, resets, hand-overs, tool changes) the same way.
A writer thread of its own turns the samples into messages (:mod:`app.recording.topics`),
the links' poses at 30 Hz from its own pinocchio data, halts and resumptions from the
ticks' modes, and writes the file (:mod:`app.recording.session_file`).

A write that fails (a full disk, an unwritable folder) stops the recording with a log
line and says why in :meth:`SessionRecorder.facts`; control goes on, and the next session
tries again.
"""

from __future__ import annotations

import contextlib
import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import orjson
import pinocchio as pin

from app.kinematics import CellModel
from app.loop.control_loop import LoopSnapshot
from app.loop.safety import InputSample
from app.recording import topics
from app.recording.recording_facts import RecordingFacts
from app.recording.recordings_folder import enforce_retention, new_recording_id
from app.recording.session_file import SessionFile
from app.store.repository import CorrectionRecord

log = logging.getLogger(__name__)
QUEUE_SAMPLES = 4096  # ticks and events waiting for the writer (16 s at 250 Hz)
TRANSFORMS_PERIOD_S = 1.0 / 30.0  # [s] the links' poses at 30 Hz
STOP_POLL_S = 0.2  # [s] how often an idle writer looks whether the service stops
AXES = ("x", "y", "z", "yaw", "pitch", "zoom", "view_azimuth", "view_elevation")


@dataclass(frozen=True)
class _Begin:
    pass


@dataclass(frozen=True)
class _End:
    reason: str


@dataclass(frozen=True)
class _Event:
    time_ns: int
    level: str
    text: str


@dataclass(frozen=True)
class _Input:
    time_ns: int
    sample: InputSample


@dataclass(frozen=True)
class _Commit:
    operator: str
    tool: str
    corrections: list[CorrectionRecord]
    revision: int
    state: dict


@dataclass(frozen=True)
class _Tick:
    snapshot: LoopSnapshot
    time_ns: int  # [ns] wall clock when the loop handed it over


_STOP = object()


class SessionRecorder:
    """One control core's recorder: a bounded queue and the thread that writes it out."""

    def __init__(
        self,
        folder: Path,
        cell: CellModel,
        period_s: float,
        *,
        metadata: dict[str, str],
        attachments: dict[str, bytes],
        max_bytes: float,
        max_days: float | None,
        memory_at: Callable[[str, str], tuple[int, dict]] | None = None,
    ) -> None:
        self.folder = folder
        self.cell = cell
        self.period_s = period_s
        self.metadata = metadata
        self.attachments = attachments
        self.max_bytes = max_bytes
        self.max_days = max_days
        #: (operator, tool) → the stored memory's (revision, state), read at a session's start.
        self.memory_at = memory_at
        self._key: tuple[str, str] | None = None  # the recorded session's operator and tool
        self._end_memory: tuple[int, dict] | None = None  # the latest committed in the session
        self._queue: queue.Queue[object] = queue.Queue(maxsize=QUEUE_SAMPLES)
        self._stopping = threading.Event()
        self._dropped = 0
        self._file: SessionFile | None = None
        self._error: str | None = None
        self._thread = threading.Thread(target=self._run, name="session-recorder", daemon=True)
        # The writer's own kinematics, for the links' poses (never the loop's data).
        self._data = cell.model.createData()
        frames = [
            (frame.name, index, frame.parentJoint)
            for index, frame in enumerate(cell.model.frames)
            if frame.type == pin.FrameType.BODY or index in (cell.camera_frame, cell.tool_frame)
        ]
        self._moving_frames = [(name, index) for name, index, joint in frames if joint != 0]
        self._static_frames = [(name, index) for name, index, joint in frames if joint == 0]
        self._wall_minus_monotonic_ns = time.time_ns() - time.monotonic_ns()

    # -- from other threads: never block -----------------------------------------------------
    def _put(self, item: object) -> None:
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            self._dropped += 1

    def tick(self, snapshot: LoopSnapshot) -> None:
        """Hand one tick to the writer (the loop thread's tick listener)."""
        self._put(_Tick(snapshot, time.time_ns()))

    def begin(self) -> None:
        """A console took control: start a new recording with the next tick."""
        self._put(_Begin())

    def end(self, reason: str) -> None:
        """Control was released (or the service stops): finish the recording."""
        self._put(_End(reason))

    def input(self, sample: InputSample) -> None:
        """Record one input of the console in control, as the core received it."""
        self._put(_Input(self._wall_ns(sample.received_at), sample))

    def event(self, text: str, level: str = "info") -> None:
        """Record an event (``level``: info, warning or error)."""
        self._put(_Event(time.time_ns(), level, text))

    def committed(
        self, operator: str, tool: str, corrections: list[CorrectionRecord], revision: int, state: dict
    ) -> None:
        """Record corrections the memory sync committed (its commit listener)."""
        self._put(_Commit(operator, tool, corrections, revision, state))

    def facts(self) -> RecordingFacts:
        """The recording in progress, its size, the samples dropped, any error."""
        current = self._file
        return RecordingFacts(
            current.path.stem if current is not None else None,
            current.size if current is not None else 0,
            self._dropped,
            self._error,
        )

    def start(self) -> None:
        """Start the writer thread."""
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Write out what is queued, finish the recording in progress and stop the writer;
        waits at most ``timeout_s`` (never blocks on a full queue)."""
        self._stopping.set()
        with contextlib.suppress(queue.Full):
            self._queue.put_nowait(_STOP)
        self._thread.join(timeout_s)
        if self._thread.is_alive():
            log.error("the recorder did not finish in %.0f s: the next start finishes the file", timeout_s)

    # -- the writer thread ------------------------------------------------------------------
    def _wall_ns(self, monotonic_s: float) -> int:
        return self._wall_minus_monotonic_ns + int(monotonic_s * 1e9)

    def _run(self) -> None:
        pending = False  # a session began: open its file with its first tick
        waiting: list[_Event | _Input] = []  # what came before that first tick
        last_mode: tuple[str, str | None] | None = None
        last_transforms = float("-inf")
        static_due = False  # the static frames are still to be written to the new file
        while True:
            try:
                item = self._queue.get(timeout=STOP_POLL_S)
            except queue.Empty:
                item = None
            if item is _STOP or (item is None and self._stopping.is_set()):
                try:
                    self._finish("service stopping")
                except Exception as error:  # the file stays for the next start to finish
                    self._fail(error)
                return
            try:
                if isinstance(item, _Begin):
                    self._finish("control handed over")
                    pending, waiting, last_mode = True, [], None
                elif isinstance(item, _End):
                    pending = False
                    self._finish(item.reason)
                elif isinstance(item, _Commit):
                    if self._file is not None and (item.operator, item.tool) == self._key:
                        self._write_commit(item)
                elif isinstance(item, _Event | _Input):
                    if self._file is not None:
                        self._write_item(item)
                    elif pending and len(waiting) < 100:
                        waiting.append(item)
                elif isinstance(item, _Tick):
                    snapshot = item.snapshot
                    if pending:
                        pending = False
                        self._open(snapshot)
                        static_due = True
                        for early in waiting:
                            self._write_item(early)
                        waiting = []
                    if self._file is None:
                        continue
                    time_ns = item.time_ns
                    if static_due:
                        # The bodies fixed to the world, once a file: Foxglove keeps a
                        # frame's latest transform.
                        static_due, last_transforms = False, float("-inf")
                        self._file.write(
                            topics.TRANSFORMS,
                            time_ns,
                            self._transforms(snapshot, time_ns, self._static_frames),
                        )
                    self._file.write(topics.TICKS, time_ns, self._tick_json(snapshot))
                    mode = (snapshot.decision.mode, snapshot.decision.halt_reason)
                    if mode != last_mode:
                        self._write_mode(time_ns, mode)
                        last_mode = mode
                    now = time_ns / 1e9
                    if now >= last_transforms + TRANSFORMS_PERIOD_S:
                        # On a 30 Hz clock of the ticks' times (a late one is not made up).
                        last_transforms = max(
                            last_transforms + TRANSFORMS_PERIOD_S, now - TRANSFORMS_PERIOD_S
                        )
                        self._file.write(
                            topics.TRANSFORMS,
                            time_ns,
                            self._transforms(snapshot, time_ns, self._moving_frames),
                        )
                    self._file.flush_if_due()
            except Exception as error:  # a full disk, or a bug: never the loop's problem
                self._fail(error)

    def _open(self, snapshot: LoopSnapshot) -> None:
        recording_id = new_recording_id()
        self.folder.mkdir(parents=True, exist_ok=True)
        metadata = {
            **self.metadata,
            "operator": snapshot.operator,
            "tool": snapshot.tool,
            "start": datetime.now(UTC).isoformat(),
        }
        self._file = SessionFile(self.folder / f"{recording_id}.mcap", metadata, self.attachments)
        self._error = None
        self._key = (snapshot.operator, snapshot.tool)
        self._end_memory = None
        if self.memory_at is not None:
            try:
                start = self.memory_at(*self._key)
            except Exception as error:  # the database is down: the recording goes on without it
                log.warning("the recording lacks the memory at its start: %s", error)
            else:
                self._file.attach(topics.MEMORY_START, _memory_json(start))
                self._end_memory = start
        log.info(
            "recording %s's session with %s to %s", snapshot.operator, snapshot.tool, self._file.path.name
        )

    def _finish(self, reason: str) -> None:
        current, self._file = self._file, None
        if current is None:
            return
        if self._end_memory is not None:
            current.attach(topics.MEMORY_END, _memory_json(self._end_memory))
        current.write(
            topics.EVENTS,
            time.time_ns(),
            topics.log_message(time.time_ns(), "info", f"recording ends: {reason}"),
        )
        current.finish({"end": datetime.now(UTC).isoformat(), "ended_by": reason})
        log.info(
            "recording %s finished (%d messages, %d bytes)",
            current.path.name,
            current.messages,
            current.path.stat().st_size,
        )
        enforce_retention(self.folder, self.max_bytes, self.max_days)

    def _fail(self, error: Exception) -> None:
        current, self._file = self._file, None
        self._error = f"recording stopped: {error}"
        log.error("%s; control goes on without it", self._error, exc_info=not isinstance(error, OSError))
        if current is not None:
            with contextlib.suppress(OSError):
                current.abandon()

    def _write_item(self, item: _Event | _Input) -> None:
        assert self._file is not None
        if isinstance(item, _Event):
            self._file.write(
                topics.EVENTS, item.time_ns, topics.log_message(item.time_ns, item.level, item.text)
            )
            return
        sample = item.sample
        joystick = sample.joystick
        message = {
            "seq": sample.seq,
            "deadman": joystick.deadman,
            "axes": {name: getattr(joystick, name) for name in AXES},
            "received_at": sample.received_at,
            "video_age_ms": sample.video_age * 1000.0 if sample.video_age is not None else None,
        }
        self._file.write(topics.INPUT, item.time_ns, orjson.dumps(message))

    def _write_commit(self, commit: _Commit) -> None:
        assert self._file is not None
        for correction in commit.corrections:
            message = {
                "revision": correction.memory_revision,
                "position": list(correction.position),
                "joystick": correction.joystick,
                "zoom_error": correction.zoom_error,
                "azimuth_error": correction.azimuth_error,
                "elevation_error": correction.elevation_error,
                "time": correction.time.isoformat(),
            }
            time_ns = int(correction.time.timestamp() * 1e9)
            self._file.write(topics.CORRECTIONS, time_ns, orjson.dumps(message))
        self._end_memory = (commit.revision, commit.state)

    def _write_mode(self, time_ns: int, mode: tuple[str, str | None]) -> None:
        assert self._file is not None
        name, reason = mode
        if name == "running":
            text, level = "running", "info"
        elif name == "estop":
            text, level = f"e-stop: {reason}", "error"
        else:
            text, level = f"halted: {reason}", "warning"
        self._file.write(topics.EVENTS, time_ns, topics.log_message(time_ns, level, text))

    def _tick_json(self, snapshot: LoopSnapshot) -> bytes:
        """The tick as ``lcp.ControlTick`` JSON (orjson: some 8× faster than json here, and
        every microsecond of this thread is one the loop may wait for the GIL)."""
        report = snapshot.report
        cell = report.cell
        dt = self.period_s
        return orjson.dumps(
            {
                "tick": snapshot.tick,
                "time": snapshot.time,
                "operator": snapshot.operator,
                "tool": snapshot.tool,
                "mode": snapshot.decision.mode,
                "halt_reason": snapshot.decision.halt_reason,
                "seq_ack": snapshot.seq_ack,
                "fr": {
                    "q": cell.fr_q,
                    "commanded_q": (cell.fr_q + cell.fr_velocity * dt),
                    "commanded_velocity": cell.fr_velocity,
                },
                "gr": {
                    "q": cell.gr_q,
                    "commanded_q": (cell.gr_q + cell.gr_velocity * dt),
                    "commanded_velocity": cell.gr_velocity,
                },
                "tool_position": cell.tool_position,
                "camera": {
                    "position": cell.camera_position,
                    "direction": cell.camera_direction,
                },
                "zoom": {
                    "commanded": report.commanded,
                    "measured": cell.zoom_distance,
                    "desired": report.desired,
                    "learned_offset": report.learned_offset,
                },
                "viewpoint": {
                    "learned": list(report.view_learned),
                    "commanded": list(report.view_commanded),
                    "applied": list(cell.viewpoint_offset),
                },
                "visibility": {"visible": cell.visible, "clearance_m": min(cell.los_clearance_m, 10.0)},
                "clearance_m": {"fr": cell.fr_clearance, "gr": cell.gr_clearance},
                "trained": report.trained or any(report.view_trained),
                "late_ticks": snapshot.late_ticks,
                "compute_ms": snapshot.compute_time * 1000.0,
            },
            option=orjson.OPT_SERIALIZE_NUMPY,
        )

    def _transforms(self, snapshot: LoopSnapshot, time_ns: int, frames: list[tuple[str, int]]) -> bytes:
        """``foxglove.FrameTransforms`` of ``frames`` (name, frame index) in the world."""
        cell = self.cell
        q = np.zeros(cell.model.nq)
        q[cell.fr.q_slice] = snapshot.report.cell.fr_q
        q[cell.gr.q_slice] = snapshot.report.cell.gr_q
        pin.framesForwardKinematics(cell.model, self._data, q)
        poses = []
        for name, index in frames:
            placement = self._data.oMf[index]
            quaternion = pin.Quaternion(placement.rotation)  # pinocchio's: robust at any angle
            poses.append(
                (
                    name,
                    placement.translation.tolist(),
                    [quaternion.x, quaternion.y, quaternion.z, quaternion.w],
                )
            )
        return topics.transforms_message(time_ns, poses)


def _memory_json(memory: tuple[int, dict]) -> bytes:
    revision, state = memory
    return orjson.dumps({"revision": revision, "state": state})
