"""The control port with the core in a child process (the service's default): the
supervisor of that process.

The child (:mod:`app.runtime.control_child`) is forked by :mod:`multiprocessing`'s fork
server (:func:`child_context`), a fresh interpreter that holds none of the web server's
threads, locks or connections. Three parts share the work:

- the link (:class:`~app.runtime.child_link.ChildLink`): the pipes, a sender thread that
  writes the commands in order and a reader thread that takes the states,
  acknowledgements and answers. No caller ever waits on a pipe, so a child that hangs
  (stopped, swapping, spinning) cannot stall the web server. A command is written at once
  when the pipe has room and nothing waits before it, and queued for the sender thread
  otherwise (a backlog of input is shed, oldest first; nothing else is);
- the supervisor, here: what the state says of the child, and what is done about it. The
  state says ``halted`` / :data:`NOT_RESPONDING` once the newest one is older than three
  control periods plus 50 ms, and questions then fail at once (503); the child is then
  told to halt too and to wait for the deadman re-pressed (:class:`RequireRearm`), so
  that what the state showed holds, whatever the child was doing meanwhile. An e-stop is
  latched here first (the state says ``estop`` at once), then sent; a child that has not
  shown it within :data:`ESTOP_CONFIRM_S` is killed. The robots then hold: a simulated
  servo stays where it is, a real robot's driver holds and its controller stops RSI by
  its own timeout. Only an e-stop reset starts a new child, which resumes from where the
  robots stood;
- the CPU policy (:class:`~app.runtime.web_process_cpus.WebProcessCpus`): with
  ``LCP_CONTROL_CPU`` set, this process keeps off the child's CPU.
"""

from __future__ import annotations

import dataclasses
import logging
import multiprocessing
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar, cast

import numpy as np

from app.loop.joystick import NEUTRAL
from app.loop.safety import Decision, silence_limit_s
from app.runtime import control_child
from app.runtime.child_link import ChildLink
from app.runtime.control_envelopes import Failed, Ready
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
)
from app.runtime.web_process_cpus import WebProcessCpus
from app.settings import Settings

T = TypeVar("T")

log = logging.getLogger(__name__)
START_TIMEOUT_S = 60.0  # [s] for the child to load the cell and the memories
STOP_TIMEOUT_S = 15.0  # [s] for the child to halt, stop the robots cleanly, commit and exit
ESTOP_CONFIRM_S = 0.2  # [s] a child that has not shown an e-stop by then is killed
SHOWN_WITHIN_S = 0.5  # [s] longest a change waits for a state that shows it
READER_LAG_LIMIT_S = 1.0  # [s] a reader this far behind counts as a child not responding
FORK_SERVER_MODULE = "app.runtime.fork_server"  # imported by the fork server before it forks
_SHOWN_IN_STATE = (SelectTool, ReloadMemory, ResetEStop)  # answered once a state shows them


@dataclass
class _Latch:
    """An e-stop latched on this side."""

    reason: str
    by: str | None
    at: float  # [s] monotonic
    confirmed: bool = False  # a state of the child has shown an e-stop since


def child_context() -> multiprocessing.context.ForkServerContext:
    """Where control processes come from: forked by :mod:`multiprocessing`'s fork server,
    which has imported the child's code once (:mod:`app.runtime.fork_server`).

    The fork server is a fresh interpreter, spawned on the first start, that runs no
    thread of ours and holds none of the web server's locks or connections, so each child
    is as clean as a spawned one; but a child starts without importing pinocchio, coal
    and the rest again, which was most of a spawned child's start. That matters most for
    a restart after an e-stop killed the child.
    """
    context = cast(multiprocessing.context.ForkServerContext, multiprocessing.get_context("forkserver"))
    context.set_forkserver_preload([FORK_SERVER_MODULE])
    return context


class ProcessControl:
    """The control core in a child process, behind the boundary of
    :class:`app.runtime.control_port.ControlPort`."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.stale_after_s = silence_limit_s(settings.control_rate_hz)  # [s]
        self._context = child_context()
        self._reap_lock = threading.Lock()  # one thread at a time waits for the child (_join)
        # One start, stop or restart at a time (two resets at once must not start two
        # children); never taken by an e-stop, which must not wait.
        self._life_lock = threading.RLock()
        self._process: multiprocessing.process.BaseProcess | None = None
        self._link: ChildLink | None = None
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
        self._cpus = WebProcessCpus()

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
        link = self._link
        if age > READER_LAG_LIMIT_S or link is None or not self._alive:
            return True
        return not link.events_waiting()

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
        try:
            process.start()
        except (EOFError, OSError) as error:  # the fork server could not start or died
            for end in (commands_in, commands_out, events_in, events_out):
                end.close()
            raise CoreError("unavailable", f"the control process could not start: {error!r}") from None
        commands_out.close()
        events_out.close()
        self._process = process
        try:
            message = events_in.recv() if events_in.poll(timeout) else None
        except (EOFError, OSError):
            process.join(2.0)
            message = Failed(f"it exited (code {process.exitcode})")
        if not isinstance(message, Ready):
            process.kill()
            process.join(2.0)
            commands_in.close()
            events_in.close()
            why = (
                message.message if isinstance(message, Failed) else f"it did not start within {timeout:.0f} s"
            )
            raise CoreError("unavailable", f"the control process could not start: {why}")
        self._accept(message.state)
        self._operator = message.state.snapshot.operator
        self._tool = message.state.snapshot.tool
        self._killed_because = None
        self.exit_reason = None
        self._link = ChildLink(commands_in, events_in, self._accept, self._input_applied, self._gone)
        self._alive = True
        self._link.start()
        self._cpus.keep_off(self.settings.control_cpu)

    def stop(self) -> None:
        """Halt and stop the child: it commits what is pending first (a child that does
        not answer is killed)."""
        with self._life_lock:
            self._stop()

    def _stop(self) -> None:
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
        if self._link is not None:
            self._link.close()
        self._cpus.release()

    def restart(self) -> None:
        """Start a new child after the last one died or was killed; it resumes from the
        robots' last positions. The operator, the tool and the controller's presence
        carry over; motion still needs the deadman released and pressed again."""
        with self._life_lock:
            self._restart()

    def _restart(self) -> None:
        if self._alive:
            raise CoreError("refused", "the control process is running; nothing to restart")
        operator, tool, connected = self._operator, self._tool, self._connected
        resume = None
        if self._state is not None:
            cell = self._state.snapshot.report.cell
            resume = (np.array(cell.fr_q), np.array(cell.gr_q))
        released = self._latch  # what the reset releases; an e-stop pressed from now on holds
        self._stop()
        if self._latch is released:
            self._latch = None
        self.start(resume)
        log.warning("control process restarted (pid %s)", self.pid)
        self.send(SetOperator(operator))
        if tool != self._tool:
            self.ask(SelectTool(tool))
        self.send(SetControllerConnected(connected))
        pressed = self._latch
        if pressed is not None:  # pressed during the restart: the new child latches it too
            self._send_latch(pressed)

    # -- commands -------------------------------------------------------------------------
    def send(self, notice: Notice) -> None:
        """Queue a notice for the child; never blocks (dropped if the child is gone)."""
        if isinstance(notice, SetOperator):
            self._operator = notice.operator
        elif isinstance(notice, SetControllerConnected):
            self._connected = notice.connected
        link = self._link
        if self._alive and link is not None:
            link.deliver(notice)

    def ask(self, question: Asks[T], timeout: float = 2.0) -> T:
        """The child's answer; fails at once (503) if it is gone or not answering."""
        if not self._alive:
            raise CoreError("unavailable", self.exit_reason or "the control process is not running")
        if self._stale():
            raise CoreError("unavailable", NOT_RESPONDING)
        link = self._link
        if link is None:  # never started
            raise CoreError("unavailable", "the control process is not running")
        value, tick = link.ask(cast(Question, question), timeout)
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
        self._send_latch(latch)

    def _send_latch(self, latch: _Latch) -> None:
        """Send ``latch`` to the child and watch that a state shows it."""
        self.send(LatchEStop(latch.reason, latch.by))
        if self._alive:
            watch = threading.Timer(ESTOP_CONFIRM_S, self._confirm_or_kill, args=(latch,))
            watch.daemon = True
            watch.start()

    def reset_estop(self, by: str | None = None) -> bool:
        """Release the e-stop (here and in the child); a dead or killed child is started
        afresh instead, which returns True."""
        with self._life_lock:
            if not self._alive:  # re-read under the lock: another reset may have restarted it
                self._restart()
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

    def _input_applied(self, seq: int, tick: int) -> None:
        for listener in list(self._ack_listeners):
            try:
                listener(seq, tick)
            except Exception:  # a listener's fault must not stop the states
                log.exception("an ack listener failed")

    def _join(self, process: multiprocessing.process.BaseProcess, timeout_s: float) -> None:
        """Wait for the child to end, one thread at a time.

        Two threads that join the same child race for its exit status: with a spawned
        child the loser of ``waitpid`` got ECHILD and read "still running"; with the fork
        server's children the status comes once over a pipe, and the loser reads its end
        (exit code 255). Either way a child that had stopped cleanly was reported wrongly.
        """
        with self._reap_lock:
            process.join(timeout_s)

    def _gone(self) -> str:
        """The child's end of the pipe closed: it is gone. The reason, for the questions
        still waiting and for the state."""
        process = self._process
        link = self._link
        if process is not None and link is not None and link.broken:  # a child we cannot hear
            log.error("killing the control process (pid %s): its link is broken", process.pid)
            process.kill()
        if process is not None:
            self._join(process, 1.0)
        exitcode = process.exitcode if process is not None else None
        self.exit_reason = self._killed_because or "the control process stopped" + (
            f" (exit code {exitcode})" if exitcode not in (None, 0) else ""
        )
        self._alive = False
        return self.exit_reason
