"""The control core: the control loop, the preference memories and their database sync.

It is what must keep time, and what owns the memories that the loop trains. The service
runs it in a process of its own (:mod:`app.runtime.process_control`) or, with
``LCP_CONTROL_PROCESS=false``, in threads of the web server's process
(:mod:`app.runtime.local_control`); either way it is driven by the typed commands of
:mod:`app.runtime.control_port`, carried out here by :meth:`ControlCore.apply`.
"""

from __future__ import annotations

import json
import logging
import time
from concurrent.futures import Future
from dataclasses import dataclass

import numpy as np

from app import __version__
from app.accounts.operator_names import is_operator_name
from app.control import CameraControlParameters, CellController, ControlError
from app.kinematics import CellModel, KinematicsError
from app.learning import MRANError
from app.learning.journaled_memory import JournaledMemory
from app.learning.presets import preset_parameters
from app.loop.control_loop import ControlLoop
from app.loop.correction_recorder import CorrectionRecorder
from app.loop.errors import LoopBusyError, MovingError
from app.loop.joystick import JoystickError
from app.loop.learning_camera import LearningCamera, ZoomParameters
from app.loop.link_monitor import LinkMonitor
from app.loop.safety import SafetySupervisor, silence_limit_s
from app.recording.recording_facts import RecordingFacts
from app.recording.recordings_folder import VIDEO_FOLDER, finish_unfinished
from app.recording.session_recorder import SessionRecorder
from app.runtime.control_port import (
    Command,
    CoreError,
    LatchEStop,
    MemoryFacts,
    ReadTiming,
    ReloadMemory,
    RequireRearm,
    ResetEStop,
    ResetTiming,
    SelectTool,
    SetControllerConnected,
    SetOperator,
    StopCore,
    SubmitInput,
)
from app.runtime.robot_drivers import close_drivers, make_drivers
from app.settings import Settings
from app.store.memory_sync import MemorySync
from app.store.repository import Repository, StoreError

log = logging.getLogger(__name__)
SHUTDOWN_RAMP_S = 0.15  # [s] the halt ramp (0.1 s) and a tick or two, before the loop stops


@dataclass
class ControlCore:
    """The loop, the memories it trains and the sync that commits and reloads them."""

    memory: JournaledMemory
    memory_sync: MemorySync
    loop: ControlLoop
    links: LinkMonitor
    recording: SessionRecorder | None = None  # None: LCP_RECORDING=off

    def start(self) -> None:
        """Start the memory sync, the recorder, the robots' link monitor, then the loop."""
        self.memory_sync.start()
        if self.recording is not None:
            self.recording.start()
            self.loop.add_tick_listener(self.recording.tick)
        self.links.start()
        self.loop.start()

    def recording_facts(self) -> RecordingFacts | None:
        """The recording in progress (None when recording is off)."""
        return self.recording.facts() if self.recording is not None else None

    def stop(self) -> None:
        """Halt (the robots ramp down), stop the loop, hold the robots, commit what is
        pending, stop the memory sync, release the robots' links."""
        self.loop.estop("service stopping")
        if self.loop.running:  # a few ticks for the halt ramp (0.1 s) before the loop stops
            time.sleep(SHUTDOWN_RAMP_S)
        self.loop.stop()
        controller = self.loop.camera.controller
        controller.fr_driver.hold()
        controller.gr_driver.hold()
        if self.loop.recorder is not None:
            self.loop.recorder.flush()
        self.memory_sync.stop()
        self.links.stop()
        close_drivers(controller.fr_driver, controller.gr_driver)
        if self.recording is not None:  # last: the robots' clean stop never waits on a disk
            self.recording.stop()

    def apply(self, command: Command) -> object:
        """Carry out one command of the boundary; returns its answer (a Future of it
        for a reload, which waits for the database). Raises CoreError."""
        loop = self.loop
        if self.recording is not None:
            self._record(command)
        try:
            match command:
                case SubmitInput(sample):
                    loop.submit_input(sample)
                case SetControllerConnected(connected):
                    loop.set_controller_connected(connected)
                case SetOperator(operator):
                    loop.set_operator(operator)
                case LatchEStop(reason, by):
                    loop.estop(reason, by=by)
                case RequireRearm(cause):
                    loop.require_rearm(cause)
                case ResetEStop(by):
                    return loop.reset_estop(by)
                case SelectTool(tool):
                    loop.select_tool(tool)
                case ReloadMemory(operator, tool):
                    return self.memory_sync.request_reload(operator, tool)
                case ReadTiming():
                    return loop.timing()
                case ResetTiming():
                    loop.reset_timing()
                case StopCore():
                    pass
                case _:
                    raise CoreError("invalid", f"not a command: {type(command).__name__}")
        except Exception as error:
            raise as_control_error(error) from None
        return None

    def _record(self, command: Command) -> None:
        """What the recording keeps of a command: inputs, sessions and events."""
        recording = self.recording
        assert recording is not None
        match command:
            case SubmitInput(sample):
                recording.input(sample)
            case SetControllerConnected(True):
                recording.begin()
            case SetControllerConnected(False):
                recording.end("control released")
            case SetOperator(operator):
                recording.event(f"{operator} takes control")
            case LatchEStop(reason, by):
                recording.event(f"e-stop latched by {by or 'the system'}: {reason}", "error")
            case ResetEStop(by):
                recording.event(f"e-stop reset by {by}", "warning")
            case RequireRearm(cause):
                recording.event(f"re-arm required: {cause}", "warning")
            case SelectTool(tool):
                recording.event(f"tool {tool} mounted")

    def memory_facts(self, operator: str, tool: str) -> MemoryFacts:
        """The unit count and revisions of one key's memory (read together)."""
        return MemoryFacts(*self.memory_sync.facts(operator, tool))


def as_control_error(error: BaseException) -> CoreError:
    """The boundary's error for an exception raised in the core.

    Only the packages' own exception families are refusals: each says what the caller
    asked wrong (an unknown tool, a value out of range, a name the store refuses) or when
    to ask again (the robots move, the loop is full, an answer timed out). Anything else,
    a built-in ``TypeError`` or ``ValueError`` included, is a fault of the core's code:
    logged with its trace and answered as the core being unavailable, never as the
    client's mistake.
    """
    if isinstance(error, CoreError):
        return error
    if isinstance(error, KinematicsError):  # the cell has no such tool or frame
        return CoreError("not_found", str(error))
    if isinstance(error, MRANError | ControlError | StoreError | JoystickError):
        return CoreError("invalid", str(error))
    if isinstance(error, MovingError):
        return CoreError("refused", str(error))
    if isinstance(error, LoopBusyError | TimeoutError):
        return CoreError("unavailable", str(error))
    log.error("the control core failed", exc_info=error)
    return CoreError("unavailable", f"the control core failed: {type(error).__name__}: {error}")


def resolved(answer: object, timeout: float) -> object:
    """``answer``, or the value of the Future it is (raising the boundary's error)."""
    if not isinstance(answer, Future):
        return answer
    try:
        return answer.result(timeout)
    except Exception as error:
        raise as_control_error(error) from None


def build_control_core(
    settings: Settings,
    repository: Repository,
    cell: CellModel,
    resume: tuple[np.ndarray, np.ndarray] | None = None,
) -> ControlCore:
    """Load the stored memories, connect the robots and make the loop (not started).

    ``resume``: the FR's and the GR's joint positions where a previous core stopped; the
    simulated robots start there (held), not at their start poses, so that a restarted
    core makes no jump (real robots report where they are themselves).

    The database must be migrated already; the loop starts on the first operator's
    memories (``admin`` if there is none yet) with the default tool mounted. Whenever an
    operator takes the loop or a tool is mounted, the memory sync loads that memory from the
    database again (another cell may have taught it since) and swaps it in between two
    ticks.
    """
    params = {**preset_parameters(settings.mran_preset), **settings.mran_params}
    memory = JournaledMemory(3, params, max_units=settings.max_memory_units)
    memory_sync = MemorySync(
        repository, memory, settings.mran_preset, warm_start=settings.warm_start == "population"
    )
    for record in repository.memories():
        if record.state:  # a forgotten memory has no network
            try:
                memory.load(record.operator, record.tool, record.state, revision=record.revision)
            except MRANError as error:  # one bad row must not stop the cell
                log.error(
                    "the stored memory of %r for %r (revision %d) is unusable and is not loaded: %s",
                    record.operator,
                    record.tool,
                    record.revision,
                    error,
                )
        memory_sync.loaded(record.operator, record.tool, record.revision, record.origin)

    period = 1.0 / settings.control_rate_hz  # [s]
    fr, gr = make_drivers(settings, cell, period, resume)
    controller = CellController(
        cell, fr, gr, period, CameraControlParameters(target_point=settings.target_point)
    )
    zoom = ZoomParameters(
        nominal=settings.nominal_zoom_m,
        minimum=settings.zoom_min_m,
        maximum=settings.zoom_max_m,
        max_change=settings.max_change_m,
        err_threshold=settings.err_threshold_m,
        train_every=settings.train_every,
    )
    supervisor = SafetySupervisor(
        settings.input_timeout_ms / 1000.0,
        settings.deadline_misses_halt,
        silence_limit_s(settings.control_rate_hz),
        video_halt=settings.video_halt_s,
        resume_window=settings.input_resume_ms / 1000.0,
    )
    # A row with a name the rule refuses (stored before it) never stops the service.
    operators = [o for o in repository.operators() if is_operator_name(o.name)]
    loop = ControlLoop(
        LearningCamera(controller, memory, zoom),
        supervisor,
        settings.control_rate_hz,
        operators[0].name if operators else "admin",
        settings.default_tool,
        recorder=CorrectionRecorder(memory_sync.requests),
        realtime_priority=settings.control_realtime_priority,
        spin=settings.control_wait == "spin",
    )
    memory_sync.run_between_ticks = loop.call
    loop.add_session_listener(memory_sync.request_reload)
    links = LinkMonitor({"fr": fr, "gr": gr}, publish=loop.set_links)
    recording = _recorder(settings, cell, period, repository, memory)
    if recording is not None:
        memory_sync.commit_listeners.append(recording.committed)
    return ControlCore(memory, memory_sync, loop, links, recording)


def _recorder(
    settings: Settings, cell: CellModel, period: float, repository: Repository, memory: JournaledMemory
) -> SessionRecorder | None:
    """The session recorder of LCP_RECORDING, after finishing what a crash left open."""
    if not settings.recording:
        return None
    folder = settings.resolved_recordings_dir
    finish_unfinished(folder)
    finish_unfinished(folder / VIDEO_FOLDER)  # the sessions' camera videos (the web side's)
    description = cell.description
    cell_file = settings.cell_file or description.root / "cell.toml"
    attachments = {}
    for path in (cell_file, description.fr_urdf, description.gr_urdf, description.structure_urdf):
        try:
            attachments[path.name] = path.read_bytes()
        except OSError as error:
            log.warning("the recordings will lack %s: %s", path, error)
    shown = settings.model_dump(mode="json", exclude={"admin_password", "database_url"})
    metadata = {
        "cell": str(cell_file),
        "software": f"learning-camera {__version__}",
        "settings": json.dumps(shown, sort_keys=True),
    }

    def memory_at(operator: str, tool: str) -> tuple[int, dict]:
        """The stored memory's revision and state (an empty network's when none is stored):
        what the session's corrections are committed onto."""
        record = repository.memory(operator, tool)
        if record is None or not record.state:
            return (record.revision if record else 0), memory.new_network().to_state()
        return record.revision, record.state

    return SessionRecorder(
        folder,
        cell,
        period,
        metadata=metadata,
        attachments=attachments,
        max_bytes=settings.recordings_max_gb * 1e9,
        max_days=settings.recordings_max_days,
        memory_at=memory_at,
    )
