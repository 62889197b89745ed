"""The websocket and REST messages, defined once as typed models (see docs/protocol.md).

Every float is finite (NaN, infinity and 1e400 are refused) and every message forbids
unknown fields, so input that fails validation never reaches the control loop.
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.accounts.operator_names import OperatorName

Axis = Annotated[float, Field(ge=-1.0, le=1.0, allow_inf_nan=False, strict=True)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Vector3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Name = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
Password = Annotated[str, Field(min_length=8, max_length=256)]


class Message(BaseModel):
    """Base of all messages: unknown fields are refused."""

    model_config = ConfigDict(extra="forbid")


# -- client → server ----------------------------------------------------------------------
class Axes(Message):
    """Joystick axes, each in [−1, 1]."""

    x: Axis = 0.0  # GR tool along world x
    y: Axis = 0.0  # GR tool along world y
    z: Axis = 0.0  # GR tool along world z
    yaw: Axis = 0.0  # GR tool about world z
    pitch: Axis = 0.0  # GR tool's axis tilted up (> 0) or down; optional (older clients: 0)
    zoom: Axis = 0.0  # zoom correction j (< 0 closer, > 0 farther)
    # Viewpoint corrections, optional (older clients: 0): > 0 turns the camera about the
    # tool point counter-clockwise seen from above (azimuth), or raises it (elevation).
    view_azimuth: Axis = 0.0
    view_elevation: Axis = 0.0


class InputMessage(Message):
    """The joystick, sent at 30–60 Hz; ``deadman`` must be held for anything to move."""

    type: Literal["input"]
    seq: int = Field(ge=0, le=2**53)  # grows by one per message
    axes: Axes
    deadman: bool = Field(strict=True)
    # [ms] since the console last showed a new frame of the camera's video (absent or
    # null: it shows none); with a camera, older than LCP_VIDEO_HALT_MS halts the robots
    video_age_ms: float | None = Field(None, ge=0.0, le=3.6e6, allow_inf_nan=False)


class EstopMessage(Message):
    """Latch an emergency stop (until ``POST /api/estop/reset``)."""

    type: Literal["estop"]


class TakeControlMessage(Message):
    """Take control of the robots openly: the previous holder is told who took it."""

    type: Literal["take_control"]


class ReleaseControlMessage(Message):
    """Give up control: the robots halt until someone takes it."""

    type: Literal["release_control"]


class BindInputChannelMessage(Message):
    """Carry this connection's input on the WebRTC peer ``peer`` too (its ``input`` data
    channel: unordered, no retransmits), the peer this session's console opened through
    ``POST /api/video/offer``. Input then arrives by both paths; the newest ``seq`` from
    either is applied and older ones are dropped. Sent again after a reconnect."""

    type: Literal["input_channel"]
    peer: str = Field(pattern=r"^[0-9a-f]{32}$")


ClientMessage = Annotated[
    InputMessage | EstopMessage | TakeControlMessage | ReleaseControlMessage | BindInputChannelMessage,
    Field(discriminator="type"),
]
#: What the input data channel carries: input and the e-stop, nothing else.
ChannelMessage = Annotated[InputMessage | EstopMessage, Field(discriminator="type")]


# -- server → client ----------------------------------------------------------------------
class ZoomState(Message):
    """Zoom distances [m]."""

    nominal: Finite  # zoom of an empty memory
    learned_offset: Finite  # the memory's output at the tool position
    commanded: Finite  # zoomDist given to the camera controller
    desired: Finite  # desiredDist with the operator's correction
    actual: Finite  # measured camera-to-target distance


class ViewpointState(Message):
    """The camera's viewpoint: offsets [deg] of its direction around the tool point from the
    nominal view, each ``[azimuth, elevation]``."""

    learned: list[Finite]  # the memory's output at the tool position
    commanded: list[Finite]  # given to the camera controller (within the limits)
    desired: list[Finite]  # with the operator's correction
    applied: list[Finite]  # how far the camera has turned from the nominal view
    limits: list[Finite]  # ± the largest commanded offsets


class RobotState(Message):
    """Joint positions of a robot and the point that matters on it."""

    q: list[Finite]  # [rad] (gantry axes [m])


class GantryRobotState(RobotState):
    """The GR."""

    tool_position: Vector3  # [m] world


class FloorRobotState(RobotState):
    """The FR."""

    camera_position: Vector3  # [m] world
    camera_direction: Vector3  # optical axis, unit, world


class CameraState(Message):
    """Where the tool point falls in the camera's image, with its calibration (the overlay)."""

    # [px] (u right, v down, from the top-left corner); null when not in the image
    tool_pixel: list[Finite] | None = Field(min_length=2, max_length=2)
    width: int = Field(ge=1, le=16384)  # [px] of the calibrated image
    height: int = Field(ge=1, le=16384)


class MemoryOrigin(Message):
    """Where a memory started: a copy of the tool's population memory."""

    population: int = Field(ge=0, le=2**63 - 1)  # the population memory's revision
    operators: int = Field(ge=0, le=2**31 - 1)  # how many operators' memories it was fitted to


class MemoryState(Message):
    """The memory in use (the operator's, for the mounted tool)."""

    units: int
    revision: int
    max_units: int  # LCP_MAX_MEMORY_UNITS: at this size the network grows no more
    full: bool  # units >= max_units: corrections only adjust the existing units
    origin: MemoryOrigin | None = None  # where it started (None: empty)


class LinkState(Message):
    """One robot's link: a simulated robot, or a real one over KUKA RSI."""

    driver: Literal["sim", "rsi", "unknown"]
    connected: bool
    cycle_ms: Finite | None = None  # the robot's cycle, measured from its packets
    ipoc: int | None = None  # the robot's latest IPOC timestamp
    robot_delay: int | None = None  # the robot's count of our late answers (its Delay)
    late_answers: int | None = None  # answers of ours over the answer budget
    max_consecutive_late: int | None = None
    answer_p99_ms: Finite | None = None  # our answer time, packet in to answer out
    packets: int | None = None
    sessions: int | None = None  # RSI sessions since start (a new one after a lost link)
    dropped_malformed: int | None = None
    dropped_foreign: int | None = None
    fault: str | None = None  # why this robot may not move now


class VisibilityState(Message):
    """Whether the camera sees the tool point: in its view, with a clear line of sight."""

    visible: bool
    clearance_m: Finite  # the line of sight's least distance to a GR or structure body (capped)
    blockers: list[str]  # bodies the line of sight touches, nearest first
    share_last_minute: Finite  # share of the last minute's ticks with the tool visible


class RecordingState(Message):
    """The session recording (``GET /api/recordings`` lists the finished ones)."""

    file: str | None  # id of the recording in progress (None: no session is being recorded)
    bytes: int  # of that file so far
    dropped: int  # samples dropped since the service started because the writer fell behind
    error: str | None  # why recording stopped (a full disk, an unwritable folder), if it did


class RecordingItem(Message):
    """One session recording, as ``GET /api/recordings`` lists it."""

    id: str
    operator: str
    tool: str
    start: str  # ISO 8601, UTC
    end: str | None  # None while the session is recorded
    bytes: int
    finished: bool  # False: in progress (or interrupted, until the next start finishes it)
    video_bytes: int | None = None  # the session's camera video (GET …/video); None: none


class IceServerItem(Message):
    """A STUN or TURN server for the console's peer connection (RTCIceServer)."""

    urls: list[str]
    username: str | None = None
    credential: str | None = None


class VideoStatus(Message):
    """The camera and its video, as ``GET /api/video`` says (every second, in the console)."""

    configured: bool  # False: LCP_CAMERA_SOURCE=none, the console shows the rendered view
    status: Literal["none", "starting", "live", "lost", "stopped"]
    error: str | None  # why the source was lost, last
    width: int | None  # [px] of the newest frame
    height: int | None
    fps: float  # [1/s] frames captured over the last 2 s
    frames: int  # captured since the service started
    opens: int  # times the source was opened (more than 1: it was lost and reopened)
    paced_epoch_ms: float | None  # [ms, Unix] release of frame 0 of a file or lavfi source
    nominal_fps: float  # [1/s] the pacing rate of a file or lavfi source
    viewers: int  # consoles receiving the video now
    codec: str
    ice_servers: list[IceServerItem]
    stereo: bool = False  # a right eye too (LCP_CAMERA_SOURCE_RIGHT): offer two video transceivers
    right_status: Literal["none", "starting", "live", "lost", "stopped"] = "none"
    right_error: str | None = None


class VideoOffer(Message):
    """A console's WebRTC offer (its local description, every ICE candidate gathered)."""

    type: Literal["offer"]
    sdp: str = Field(min_length=1, max_length=65536)


class VideoAnswer(Message):
    """The service's answer, with its ICE candidates, and the peer's id."""

    type: Literal["answer"]
    sdp: str
    peer: str


class StateMessage(Message):
    """The controller's state, sent at 30 Hz or more and by ``GET /api/state``."""

    type: Literal["state"] = "state"
    tick: int
    time: Finite  # [s] since the service started
    seq_ack: int  # last input applied by the loop (-1: none)
    operator: str
    tool: str
    mode: Literal["running", "halted", "estop"]
    halt_reason: str | None
    holding: bool = False  # halted by late input, resumes without a re-press if it returns
    holds: int = 0  # holds on late input since the control loop started
    estop_by: str | None  # operator who latched the last e-stop (None: the system, or none yet)
    estop_reset_by: str | None  # operator who reset it (None while latched, or never reset)
    zoom: ZoomState
    viewpoint: ViewpointState
    pointing_error_deg: Finite
    gr: GantryRobotState
    fr: FloorRobotState
    clearance_m: Finite  # least FR distance to the GR and the structure (capped)
    memory: MemoryState
    input_age_ms: Finite | None  # age of the latest input by the server's clock
    late_ticks: int
    worst_lateness_ms: Finite
    controller: bool  # whether this connection controls the robots
    controller_name: str | None  # the operator in control (None: nobody)
    observers: int  # connections that only observe
    links: dict[Literal["fr", "gr"], LinkState]  # each robot's link
    visibility: VisibilityState
    recording: RecordingState | None = None  # None: recording is off (LCP_RECORDING=off)
    camera: CameraState  # the calibrated camera's view of the tool


class InputChannelMessage(Message):
    """The connection's input now also travels on the WebRTC peer ``peer``."""

    type: Literal["input_channel"] = "input_channel"
    peer: str


class ControlMessage(Message):
    """Control moved: sent to every connection whose role changed."""

    type: Literal["control"] = "control"
    controller: bool  # whether this connection controls now
    holder: str | None  # the operator in control now
    message: str


class AckMessage(Message):
    """Sent as soon as the loop has applied input ``seq``."""

    type: Literal["ack"] = "ack"
    seq: int
    tick: int
    # Of this connection's input, by the time of this ack: the messages applied (each seq
    # once, by either path), and those that came on the input data channel (first or not).
    # With the seqs sent, the console tells the share lost on the line, and on the channel.
    received: int = 0
    channel_received: int = 0


class ErrorMessage(Message):
    """A refused message and why; nothing moved because of it."""

    type: Literal["error"] = "error"
    message: str


# -- REST ---------------------------------------------------------------------------------
class Health(Message):
    """``GET /api/health``."""

    status: Literal["ok", "unavailable"]  # unavailable: the control loop does not answer
    loop_running: bool


class ToolInfo(Message):
    """One tool of the cell."""

    name: str
    label: str
    tcp_xyz: Vector3  # [m] in the tool changer's frame


class SessionUpdate(Message):
    """``PUT /api/session``: mount another tool (only while the robots are halted)."""

    tool: str = Field(min_length=1, max_length=64)


class SessionInfo(Message):
    """The session: whose memories, which tool."""

    operator: str
    tool: str


class EstopState(Message):
    """The e-stop latch, and who latched or reset it."""

    mode: Literal["running", "halted", "estop"]
    halt_reason: str | None
    by: str | None = None  # the operator who latched (``POST /api/estop``) or reset it


class LoopTiming(Message):
    """``GET /api/diagnostics/loop``: the control loop's timing."""

    ticks: int
    late_ticks: int
    late_ratio: Finite
    worst_lateness_ms: Finite
    compute_p50_ms: Finite
    compute_p99_ms: Finite
    compute_max_ms: Finite
    compute_cpu_p50_ms: Finite  # the loop thread's own CPU time per tick: compute minus
    compute_cpu_p99_ms: Finite  # the time it waited (GIL, preemption)
    rate_hz: Finite


# -- accounts -------------------------------------------------------------------------------
class LoginRequest(Message):
    """``POST /api/login``."""

    name: str = Field(min_length=1, max_length=64)
    password: str = Field(min_length=1, max_length=256)


class LoginAnswer(Message):
    """A session token (also set as an HttpOnly cookie)."""

    token: str
    operator: str
    role: Literal["operator", "admin"]


class OperatorInfo(Message):
    """An account."""

    name: str
    role: Literal["operator", "admin"]
    in_population: bool = True  # their memories teach the tools' population memories


class OperatorUpdate(Message):
    """``PATCH /api/operators/{name}`` (admin): what changes."""

    in_population: bool


class LoginStatus(Message):
    """``GET /api/login``: whether the caller is logged in, and as whom."""

    logged_in: bool
    operator: OperatorInfo | None = None


class OperatorCreate(Message):
    """``POST /api/operators`` (admin)."""

    name: OperatorName  # the rule of app/accounts/operator_names.py, as the command line
    password: Password
    role: Literal["operator", "admin"] = "operator"


# -- preferences ----------------------------------------------------------------------------
MEMORY_FORMAT: Literal["learning-camera/memory"] = "learning-camera/memory"


class PreferenceSummary(Message):
    """One stored memory."""

    operator: str
    tool: str
    units: int
    revision: int
    updated_at: datetime


class MemoryDocument(Message):
    """An exported memory: the network state with its parameters, operator, tool, revision.

    Version 1: ``network`` is the zoom network's M-RAN state. Version 2: it may also be the
    state with the viewpoint networks (``{"format": "preference-networks", "version": 2,
    "zoom", "viewpoint"}``, :mod:`app.learning.preference_networks`). A memory without
    viewpoint networks is exported as version 1, as before.
    """

    format: Literal["learning-camera/memory"] = MEMORY_FORMAT
    version: Literal[1, 2] = 1
    operator: OperatorName
    tool: Name
    revision: int = Field(ge=0, le=2**63 - 1)
    units: int = Field(ge=0, le=2**63 - 1)
    parameters: dict[str, Any]  # the zoom network's hyper-parameters
    network: dict[str, Any]  # PreferenceNetworks.to_state(): validated by its from_state
    exported_at: datetime | None = None
    origin: MemoryOrigin | None = None  # where it started (None: empty)


POPULATION_FORMAT: Literal["learning-camera/population"] = "learning-camera/population"


class PopulationSummary(Message):
    """One tool's newest population memory."""

    tool: str
    revision: int
    operators: int  # memories it was fitted to
    units: int  # of the zoom network
    built_at: datetime


class PopulationDocument(Message):
    """An exported population memory: the networks a new operator's memory starts from."""

    format: Literal["learning-camera/population"] = POPULATION_FORMAT
    version: Literal[1] = 1
    tool: Name
    revision: int = Field(ge=0, le=2**63 - 1)
    operators: int = Field(ge=0, le=2**31 - 1)
    units: int = Field(ge=0, le=2**63 - 1)
    parameters: dict[str, Any]  # the zoom network's hyper-parameters
    network: dict[str, Any]  # PreferenceNetworks.to_state(), as a memory's
    built_at: datetime | None = None
    exported_at: datetime | None = None


class MemoryReset(Message):
    """``POST /api/preferences/{operator}/{tool}/reset``: start the memory again."""

    to: Literal["empty", "population"]


class CorrectionItem(Message):
    """One logged correction."""

    id: int
    time: datetime
    operator: str
    tool: str
    position: list[float]  # [m]
    joystick: float
    error: float  # [m] (0: only the viewpoint was trained)
    memory_revision: int
    azimuth_error: float | None = None  # [rad] the viewpoint's err, null: not trained
    elevation_error: float | None = None  # [rad]


class CorrectionPage(Message):
    """``GET /api/corrections``: newest first."""

    total: int
    offset: int
    limit: int
    items: list[CorrectionItem]
