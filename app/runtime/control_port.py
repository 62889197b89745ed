"""The one boundary between the web side and the control core.

Everything the web server (routes, the websocket, the scene) may do with the control
core goes through a :class:`ControlPort`: typed commands go in, typed states come back,
and failures come back as a :class:`CoreError` of a known kind. Two implementations
exist: :class:`app.runtime.process_control.ProcessControl` (the core in a child process:
the service's default) and :class:`app.runtime.local_control.LocalControl` (the core in
this process: for tests and the ``LCP_CONTROL_PROCESS=false`` comparison). No route
knows which one it has.

Commands are of two sorts:

- **notices** (:data:`Notice`): sent without waiting, in order, never blocking the caller
  (input, the controller's presence, the operator, the e-stop, a re-arm required);
- **questions** (:data:`Question`): answered by the core (a value, or a CoreError);
  asking blocks the calling thread for at most a timeout, so async code asks from a
  worker thread (FastAPI runs the sync routes so).

The memories themselves never cross the boundary: the web side reads committed memories,
exports and the correction log from the database, and the state carries the live key's
unit count and revisions (:class:`MemoryFacts`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, Literal, NamedTuple, Protocol, TypeVar

from app.loop.control_loop import LoopSnapshot
from app.loop.loop_timing import LoopTimingFigures
from app.loop.safety import InputSample
from app.recording.recording_facts import RecordingFacts

NOT_RESPONDING = "control process not responding"


# -- notices: sent without an answer ---------------------------------------------------------
@dataclass(frozen=True)
class SubmitInput:
    """The latest joystick input of the controlling console."""

    sample: InputSample


@dataclass(frozen=True)
class SetControllerConnected:
    """Whether a controlling connection is present (its loss halts at once)."""

    connected: bool


@dataclass(frozen=True)
class SetOperator:
    """Serve this operator's memories from the next tick on."""

    operator: str


@dataclass(frozen=True)
class LatchEStop:
    """Latch an e-stop; ``by`` is the operator who pressed it (None: the system)."""

    reason: str
    by: str | None = None


@dataclass(frozen=True)
class RequireRearm:
    """Halt at the next tick and wait for the deadman released and pressed, naming
    ``cause``: the web side showed the robots as halted for it."""

    cause: str


Notice = SubmitInput | SetControllerConnected | SetOperator | LatchEStop | RequireRearm


# -- questions: answered by the core ---------------------------------------------------------
T = TypeVar("T")


class Asks(Generic[T]):
    """A question whose answer is a ``T`` (:meth:`ControlPort.ask` returns it typed)."""


@dataclass(frozen=True)
class ResetEStop(Asks[bool]):
    """Release the e-stop latch (answer: whether there was one)."""

    by: str | None = None


@dataclass(frozen=True)
class SelectTool(Asks[None]):
    """Mount a tool between two ticks (refused while the robots move)."""

    tool: str


@dataclass(frozen=True)
class ReloadMemory(Asks[int]):
    """Load a key's stored memory into the live one, after an import or a forget
    (answer: the committed revision the loop now uses)."""

    operator: str
    tool: str


@dataclass(frozen=True)
class ReadTiming(Asks[LoopTimingFigures]):
    """The loop's timing figures."""


@dataclass(frozen=True)
class ResetTiming(Asks[None]):
    """Start the timing figures afresh."""


@dataclass(frozen=True)
class StopCore(Asks[None]):
    """Halt, commit what is pending and stop (the process implementation's last question)."""


Question = ResetEStop | SelectTool | ReloadMemory | ReadTiming | ResetTiming | StopCore
Command = Notice | Question


# -- what comes back -----------------------------------------------------------------------
class MemoryFacts(NamedTuple):
    """What the web side shows of the live key's memory, sent with each snapshot."""

    units: int  # of the zoom and viewpoint networks together
    revision: int  # grows with every change in the core
    committed_revision: int  # the latest one in the database
    full: bool = False  # a network has reached its unit bound (it grows no more)
    origin: dict[str, Any] | None = None  # {"population": revision, "operators": N}; None: empty


@dataclass(frozen=True)
class CoreState:
    """One snapshot of the loop and the facts of the memory it serves."""

    snapshot: LoopSnapshot
    memory: MemoryFacts
    recording: RecordingFacts | None = None  # None: recording is off


ErrorKind = Literal["refused", "not_found", "invalid", "unavailable"]


class CoreError(Exception):
    """A command the core refused, could not carry out, or never got."""

    def __init__(self, kind: ErrorKind, message: str) -> None:
        super().__init__(message)
        self.kind = kind
        self.message = message

    def __reduce__(self) -> tuple:  # pickled across the boundary with its kind
        return (CoreError, (self.kind, self.message))


class ControlPort(Protocol):
    """What the web side may do with the control core."""

    @property
    def operator(self) -> str:
        """Whose memories the core serves (as the web side last told it)."""
        ...

    @property
    def tool(self) -> str:
        """The mounted tool (as the core last confirmed)."""
        ...

    @property
    def running(self) -> bool:
        """Whether the core runs and answers (a hung core does not count)."""
        ...

    @property
    def pid(self) -> int | None:
        """The process id of the core (this process's for the in-process core)."""
        ...

    def start(self) -> None:
        """Start the core and wait until its loop ticks (CoreError if it cannot)."""
        ...

    def stop(self) -> None:
        """Halt the robots, commit what is pending, stop the core."""
        ...

    def state(self) -> CoreState | None:
        """The latest state; a core that stopped answering reads as halted, a latched
        e-stop reads as an e-stop at once, whatever the core has said yet."""
        ...

    def send(self, notice: Notice) -> None:
        """Hand a notice to the core; never blocks, never raises (dropped if it is gone)."""
        ...

    def ask(self, question: Asks[T], timeout: float = 2.0) -> T:
        """The core's answer to ``question``, of the type it asks for; raises CoreError. Blocks at most
        ``timeout`` seconds: call it from a worker thread, never from async code."""
        ...

    def estop(self, reason: str, by: str | None = None) -> None:
        """Latch an e-stop here and in the core; returns at once whatever the core does."""
        ...

    def reset_estop(self, by: str | None = None) -> bool:
        """Release the e-stop; a core that died or was killed is started afresh (the
        robots were held meanwhile). Returns True if a new core was started."""
        ...

    def add_ack_listener(self, listener: Callable[[int, int], None]) -> None:
        """Call ``listener(seq, tick)`` (from another thread) when input ``seq`` is applied."""
        ...

    def remove_ack_listener(self, listener: Callable[[int, int], None]) -> None:
        """Stop calling ``listener``."""
        ...
