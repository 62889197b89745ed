"""The control port with the core in a child process (the service's default).

The child (:mod:`app.runtime.control_child`) is started with :mod:`multiprocessing`'s
``spawn`` context: a fresh interpreter that inherits none of the web server's threads,
locks or connections. Two threads of this process talk to it: a sender that writes the
commands in order, and a reader that takes its states, acknowledgements and answers.
No caller ever waits on the pipe itself, so a child that hangs (stopped, swapping,
spinning) cannot stall the web server:

- a command is written at once when the pipe has room and nothing waits before it, and
  queued for the sender thread otherwise (a backlog of input is shed, oldest first;
  nothing else is);
- the state says ``halted`` / :data:`NOT_RESPONDING` once the newest one is older than
  three control periods plus 50 ms, and questions then fail at once (503); the child is
  then told to halt too and to wait for the deadman re-pressed (:class:`RequireRearm`),
  so that what the state showed holds, whatever the child was doing meanwhile;
- an e-stop is latched here first (the state says ``estop`` at once), then sent; a child
  that has not shown it within :data:`ESTOP_CONFIRM_S` is killed. The robots then hold:
  a simulated servo stays where it is, a real robot's driver holds and its controller
  stops RSI by its own timeout. Only an e-stop reset starts a new child, which resumes
  from where the robots stood.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import multiprocessing
import select
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass
from multiprocessing.connection import Connection
from multiprocessing.reduction import ForkingPickler
from typing import TypeVar, cast

import numpy as np

from app.loop.joystick import NEUTRAL
from app.loop.safety import Decision, silence_limit_s
from app.runtime import control_child
from app.runtime.control_child import Answered, Asked, Failed, InputApplied, Ready, Refused
from app.runtime.control_port import (
    NOT_RESPONDING,
    Asks,
    CoreError,
    CoreState,
    LatchEStop,
    Notice,
    Question,
    ReloadMemory,
    RequireRearm,
    ResetEStop,
    SelectTool,
    SetControllerConnected,
    SetOperator,
    StopCore,
    SubmitInput,
)
from app.scheduling.cpu_affinity import AffinityError, pin_process, usable_cpus
from app.settings import Settings

T = TypeVar("T")

log = logging.getLogger(__name__)
START_TIMEOUT_S = 60.0  # [s] for the child to load the cell and the memories
STOP_TIMEOUT_S = 15.0  # [s] for the child to halt, stop the robots cleanly, commit and exit
ESTOP_CONFIRM_S = 0.2  # [s] a child that has not shown an e-stop by then is killed
SHOWN_WITHIN_S = 0.5  # [s] longest a change waits for a state that shows it
READER_LAG_LIMIT_S = 1.0  # [s] a reader this far behind counts as a child not responding
MAX_WAITING = 500  # commands queued for a child that does not read them (input is shed)
DIRECT_WRITE_BYTES = 4000  # [B] a command this small is written at once (under a page)
_SHOWN_IN_STATE = (SelectTool, ReloadMemory, ResetEStop)  # answered once a state shows them


@dataclass
class _Latch:
    """An e-stop latched on this side."""

    reason: str
    by: str | None
    at: float  # [s] monotonic
    confirmed: bool = False  # a state of the child has shown an e-stop since


class _CommandSender:
    """Writes the commands to the child, in order, without ever blocking the caller.

    A command goes straight into the pipe when nothing waits before it and the pipe has
    room for it (the usual case: no thread hop, no added latency); otherwise it is queued
    for the sender thread (:meth:`run`), which may block on a child that does not read.
    A backlog sheds its oldest input, nothing else.
    """

    def __init__(self, commands: Connection) -> None:
        self._commands = commands
        self._items: deque[object] = deque()
        self._ready = threading.Condition()
        self._writing = threading.Lock()  # held while a command is taken and written
        self._poll = select.poll()
        self._poll.register(commands.fileno(), select.POLLOUT)
        self._closed = False

    def deliver(self, item: object) -> None:
        """Send or queue ``item``; never blocks."""
        if not self._items and self._writing.acquire(blocking=False):
            try:
                if not self._items and not self._closed:
                    data = ForkingPickler.dumps(item)
                    # A pipe that polls writable has a free page: one write this small
                    # goes in whole, at once.
                    if len(data) <= DIRECT_WRITE_BYTES and self._poll.poll(0):
                        self._commands.send_bytes(data)
                        return
            except (OSError, ValueError):
                return  # the child is gone: the reader thread reports it
            finally:
                self._writing.release()
        with self._ready:
            if self._closed:
                return
            self._items.append(item)
            if len(self._items) > MAX_WAITING:
                oldest_input = next((i for i in self._items if isinstance(i, SubmitInput)), None)
                if oldest_input is not None:
                    self._items.remove(oldest_input)
            self._ready.notify()

    def run(self) -> None:
        """The sender thread: write what is queued until closed or the pipe breaks."""
        while True:
            with self._ready:
                while not self._items and not self._closed:
                    self._ready.wait()
                if self._closed:
                    return
            with self._writing:  # taken and written under one lock: order is kept
                with self._ready:
                    item = self._items.popleft() if self._items else None
                if item is None:
                    continue
                try:
                    self._commands.send(item)
                except (OSError, ValueError):
                    return

    def close(self) -> None:
        """Stop: nothing more is sent."""
        with self._ready:
            self._closed = True
            self._items.clear()
            self._ready.notify_all()


class ProcessControl:
    """The control core in a child process, behind the boundary of
    :class:`app.runtime.control_port.ControlPort`."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.stale_after_s = silence_limit_s(settings.control_rate_hz)  # [s]
        self._context = multiprocessing.get_context("spawn")
        self._reap_lock = threading.Lock()  # one thread at a time waits for the child (_join)
        self._process: multiprocessing.process.BaseProcess | None = None
        self._commands: Connection | None = None
        self._events: Connection | None = None
        self._sender: _CommandSender | None = None
        self._threads: list[threading.Thread] = []
        self._pending: dict[int, Future] = {}
        self._pending_lock = threading.Lock()
        self._ids = itertools.count(1)
        self._state: CoreState | None = None
        self._received_at = 0.0  # [s] monotonic, of the newest state
        self._silence_shown = False  # a state said NOT_RESPONDING since the newest state came
        self._latch: _Latch | None = None
        self._killed_because: str | None = None
        self._ack_listeners: list[Callable[[int, int], None]] = []
        self._operator = "admin"
        self._tool = ""
        self._connected = False
        self._alive = False
        self.exit_reason: str | None = None
        self._own_cpus: set[int] | None = None  # this process's CPUs before keeping off one

    # -- what the web side reads ----------------------------------------------------------
    @property
    def operator(self) -> str:
        """Whose memories the core serves (as this side last told it)."""
        return self._operator

    @property
    def tool(self) -> str:
        """The mounted tool."""
        return self._tool

    @property
    def connected(self) -> bool:
        """Whether a controlling connection is present (as this side last told it)."""
        return self._connected

    @property
    def alive(self) -> bool:
        """Whether the child runs (it may still have stopped answering)."""
        return self._alive

    @property
    def running(self) -> bool:
        """Whether the child runs and answers."""
        return self._alive and not self._stale()

    @property
    def pid(self) -> int | None:
        """The child's process id (None before it starts)."""
        return self._process.pid if self._process is not None else None

    def _stale(self) -> bool:
        """Whether the child has been silent for longer than :attr:`stale_after_s`. States
        already waiting in the pipe are the child speaking (this process was starved of the
        CPU, and its reader has not read them yet), up to :data:`READER_LAG_LIMIT_S`."""
        age = time.monotonic() - self._received_at  # [s]
        if age <= self.stale_after_s:
            return False
        events = self._events
        if age > READER_LAG_LIMIT_S or events is None or not self._alive:
            return True
        try:
            return not events.poll(0)  # a readiness check only: the reader thread reads
        except (OSError, ValueError, EOFError):
            return True

    def state(self) -> CoreState | None:
        """The newest state, as this side knows it: a dead child reads as an e-stop with
        the reason, a latched e-stop as an e-stop at once, a silent child as halted."""
        state = self._state
        if state is None:
            return None
        snapshot = state.snapshot
        latch = self._latch
        decision = None
        if not self._alive:
            reason = self.exit_reason or "the control process is not running"
            if latch is not None:
                reason = f"{latch.reason}; {reason}"
            decision = Decision(mode="estop", halt_reason=reason, joystick=NEUTRAL)
        elif latch is not None and snapshot.decision.mode != "estop":
            decision = Decision(mode="estop", halt_reason=latch.reason, joystick=NEUTRAL)
        elif self._stale() and snapshot.decision.mode != "estop":
            decision = Decision(mode="halted", halt_reason=NOT_RESPONDING, joystick=NEUTRAL)
            self._halt_as_shown()
        if decision is None:
            return state
        if latch is not None:  # latched here: by whom, and not reset (the child may lag)
            snapshot = dataclasses.replace(snapshot, estop_by=latch.by, estop_reset_by=None)
        return CoreState(dataclasses.replace(snapshot, decision=decision), state.memory, state.recording)

    def _halt_as_shown(self) -> None:
        """A state now says the robots are halted, not responding: the core is told to halt
        too and to wait for the deadman re-pressed, once per silence. A core that only
        seemed silent (its states late, its loop running) halts at once; a stalled one
        when it runs again (it also halts on its own then, for the stall)."""
        if not self._silence_shown:
            self._silence_shown = True
            self.send(RequireRearm(NOT_RESPONDING))

    # -- life ---------------------------------------------------------------------------
    def start(
        self, resume: tuple[np.ndarray, np.ndarray] | None = None, timeout: float = START_TIMEOUT_S
    ) -> None:
        """Start the child and wait until its loop runs (``resume``: where the simulated
        robots start). It takes a CPU of its own when ``control_cpu`` is set (this process
        then keeps off it)."""
        commands_out, commands_in = self._context.Pipe(duplex=False)
        events_in, events_out = self._context.Pipe(duplex=False)
        process = self._context.Process(
            target=control_child.run,
            args=(self.settings, resume, commands_out, events_out),
            name="learning-camera-control",
        )
        process.start()
        commands_out.close()
        events_out.close()
        self._process, self._commands, self._events = process, commands_in, events_in
        try:
            message = events_in.recv() if events_in.poll(timeout) else None
        except (EOFError, OSError):
            process.join(2.0)
            message = Failed(f"it exited (code {process.exitcode})")
        if not isinstance(message, Ready):
            process.kill()
            process.join(2.0)
            why = (
                message.message if isinstance(message, Failed) else f"it did not start within {timeout:.0f} s"
            )
            raise CoreError("unavailable", f"the control process could not start: {why}")
        self._accept(message.state)
        self._operator = message.state.snapshot.operator
        self._tool = message.state.snapshot.tool
        self._killed_because = None
        self.exit_reason = None
        self._sender = _CommandSender(commands_in)
        self._alive = True
        self._threads = [
            threading.Thread(target=self._sender.run, name="control-commands", daemon=True),
            threading.Thread(target=self._read_events, args=(events_in,), name="control-events", daemon=True),
        ]
        for thread in self._threads:
            thread.start()
        self._keep_off_control_cpu()

    def stop(self) -> None:
        """Halt and stop the child: it commits what is pending first (a child that does
        not answer is killed)."""
        process = self._process
        if process is None:
            return
        if self.running:
            try:
                self.ask(StopCore(), timeout=STOP_TIMEOUT_S)
            except CoreError:
                log.warning("the control process did not answer the stop request")
        elif self._alive:
            log.error("the control process does not answer; killing it")
            process.kill()
        self._join(process, STOP_TIMEOUT_S)
        if process.exitcode is None:
            log.error("the control process did not stop; killing it")
            process.kill()
            self._join(process, 2.0)
        if self._sender is not None:
            self._sender.close()
        for thread in self._threads:
            thread.join(2.0)
        for end in (self._commands, self._events):
            if end is not None:
                end.close()
        self._release_cpus()

    def restart(self) -> None:
        """Start a new child after the last one died or was killed; it resumes from the
        robots' last positions. The operator, the tool and the controller's presence
        carry over; motion still needs the deadman released and pressed again."""
        if self._alive:
            raise CoreError("refused", "the control process is running; nothing to restart")
        operator, tool, connected = self._operator, self._tool, self._connected
        resume = None
        if self._state is not None:
            cell = self._state.snapshot.report.cell
            resume = (np.array(cell.fr_q), np.array(cell.gr_q))
        self.stop()
        self._latch = None
        self.start(resume)
        log.warning("control process restarted (pid %s)", self.pid)
        self.send(SetOperator(operator))
        if tool != self._tool:
            self.ask(SelectTool(tool))
        self.send(SetControllerConnected(connected))

    # -- commands -------------------------------------------------------------------------
    def send(self, notice: Notice) -> None:
        """Queue a notice for the child; never blocks (dropped if the child is gone)."""
        if isinstance(notice, SetOperator):
            self._operator = notice.operator
        elif isinstance(notice, SetControllerConnected):
            self._connected = notice.connected
        sender = self._sender
        if self._alive and sender is not None:
            sender.deliver(notice)

    def ask(self, question: Asks[T], timeout: float = 2.0) -> T:
        """The child's answer; fails at once (503) if it is gone or not answering."""
        if not self._alive:
            raise CoreError("unavailable", self.exit_reason or "the control process is not running")
        if self._stale():
            raise CoreError("unavailable", NOT_RESPONDING)
        answer: Future = Future()
        asked = Asked(next(self._ids), cast(Question, question))
        sender = self._sender
        if sender is None:  # never started
            raise CoreError("unavailable", "the control process is not running")
        with self._pending_lock:
            self._pending[asked.id] = answer
        sender.deliver(asked)
        try:
            value, tick = answer.result(timeout)
        except FutureTimeout:
            raise CoreError(
                "unavailable",
                f"the control process did not answer {type(question).__name__} within {timeout:g} s",
            ) from None
        finally:
            with self._pending_lock:
                self._pending.pop(asked.id, None)
        if isinstance(question, SelectTool):
            self._tool = question.tool
        if isinstance(question, _SHOWN_IN_STATE):  # so that a state read next shows it
            deadline = time.monotonic() + SHOWN_WITHIN_S
            while self._alive and time.monotonic() < deadline:
                state = self._state
                if state is not None and state.snapshot.tick > tick:
                    break
                time.sleep(0.002)
        return cast(T, value)

    def estop(self, reason: str, by: str | None = None) -> None:
        """Latch an e-stop here (the state shows it at once) and in the child; a child
        that has not shown it within :data:`ESTOP_CONFIRM_S` is killed."""
        latch = _Latch(reason, by, time.monotonic())
        self._latch = latch
        self.send(LatchEStop(reason, by))
        if self._alive:
            watch = threading.Timer(ESTOP_CONFIRM_S, self._confirm_or_kill, args=(latch,))
            watch.daemon = True
            watch.start()

    def reset_estop(self, by: str | None = None) -> bool:
        """Release the e-stop (here and in the child); a dead or killed child is started
        afresh instead, which returns True."""
        if not self._alive:
            self.restart()
            return True
        latch = self._latch
        self.ask(ResetEStop(by))  # answered after the latch, in order: the child had it
        if latch is not None:
            latch.confirmed = True
        if self._latch is latch:
            self._latch = None
        return False

    def add_ack_listener(self, listener: Callable[[int, int], None]) -> None:
        """Call ``listener(seq, tick)`` (from the reader thread) when input ``seq`` is applied."""
        self._ack_listeners.append(listener)

    def remove_ack_listener(self, listener: Callable[[int, int], None]) -> None:
        """Stop calling ``listener``."""
        if listener in self._ack_listeners:
            self._ack_listeners.remove(listener)

    # -- the threads ----------------------------------------------------------------------
    def _confirm_or_kill(self, latch: _Latch) -> None:
        # Only the latch still in force: a reset or a newer e-stop (with its own watch)
        # replaced this one.
        if latch.confirmed or self._latch is not latch or not self._alive or self._process is None:
            return
        self._killed_because = (
            f"control process killed: it did not confirm the e-stop within {ESTOP_CONFIRM_S * 1000:.0f} ms"
        )
        log.error("%s (pid %s); an e-stop reset starts a new one", self._killed_because, self.pid)
        self._process.kill()

    def _accept(self, state: CoreState) -> None:
        self._state = state
        self._received_at = time.monotonic()
        self._silence_shown = False
        latch = self._latch
        if latch is not None and state.snapshot.decision.mode == "estop":
            latch.confirmed = True

    def _read_events(self, events: Connection) -> None:
        while True:
            try:
                message = events.recv()
            except (EOFError, OSError):
                break
            if isinstance(message, InputApplied):
                for listener in list(self._ack_listeners):
                    try:
                        listener(message.seq, message.tick)
                    except Exception:  # a listener's fault must not stop the states
                        log.exception("an ack listener failed")
            elif isinstance(message, CoreState):
                self._accept(message)
            elif isinstance(message, Answered | Refused):
                with self._pending_lock:
                    answer = self._pending.pop(message.id, None)
                if answer is not None:
                    if isinstance(message, Answered):
                        answer.set_result((message.value, message.tick))
                    else:
                        answer.set_exception(message.error)
        self._gone()

    def _join(self, process: multiprocessing.process.BaseProcess, timeout_s: float) -> None:
        """Wait for the child to end, one thread at a time.

        Two threads that join the same child race in ``waitpid``: the one that loses gets
        ECHILD, which multiprocessing takes as "still running" (its ``exitcode`` None), and
        a child that had stopped cleanly was then reported as hung and killed.
        """
        with self._reap_lock:
            process.join(timeout_s)

    def _gone(self) -> None:
        process = self._process
        if process is not None:
            self._join(process, 1.0)
        exitcode = process.exitcode if process is not None else None
        self.exit_reason = self._killed_because or "the control process stopped" + (
            f" (exit code {exitcode})" if exitcode not in (None, 0) else ""
        )
        self._alive = False
        if self._sender is not None:
            self._sender.close()
        with self._pending_lock:
            pending, self._pending = self._pending, {}
        for answer in pending.values():
            answer.set_exception(CoreError("unavailable", self.exit_reason))

    # -- CPUs -----------------------------------------------------------------------------
    def _keep_off_control_cpu(self) -> None:
        """Move this process's threads to the other CPUs, so that the web server never
        takes the control loop's core (a machine with one CPU shares it, with a warning)."""
        cpu = self.settings.control_cpu
        if cpu is None:
            return
        try:
            own = usable_cpus()
            others = own - {cpu}
            if not others:
                log.warning("CPU %d is this machine's only CPU: the web server shares it", cpu)
                return
            self._own_cpus = own  # restored on stop, also after a partial failure
            pin_process(others)
        except AffinityError as error:
            log.warning("could not keep the web server off CPU %d: %s", cpu, error)
            return
        log.info("control process on CPU %d; the web server on CPUs %s", cpu, sorted(others))

    def _release_cpus(self) -> None:
        if self._own_cpus is not None:
            try:
                pin_process(self._own_cpus)
            except AffinityError as error:
                log.warning("could not restore this process's CPUs: %s", error)
            self._own_cpus = None
