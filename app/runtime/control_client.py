"""The control core in a process of its own: the service's side.

:class:`ControlProcess` starts the child (:mod:`app.runtime.control_process`) and offers
the same three faces as the in-process core, so that routes, the websocket and the scene
work with either: ``loop`` (snapshots, input, e-stop, session), ``memory`` (the
preference memories) and ``writer`` (committed revisions).

Snapshots arrive on a reader thread and replace :attr:`LoopProxy.snapshot` by reference,
as the in-process loop does; acknowledgements of applied input arrive on their own, sent
by the child's loop thread.
Input, the controller's presence and the operator are sent without waiting; everything
else is a request that waits for the child's answer (a few hundred µs), and the child's
errors come back as the same exception types.

If the child dies, the snapshot says ``estop`` with the reason, ``running`` turns false
and every request fails; the robots' drivers halt on their own when commands stop.
"""

from __future__ import annotations

import dataclasses
import itertools
import logging
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection
from typing import Any

from app.kinematics import KinematicsError
from app.learning import MRAN, MRANError
from app.loop.control_loop import LoopSnapshot
from app.loop.joystick import NEUTRAL
from app.loop.safety import Decision, InputSample
from app.runtime.control_process import MemoryFacts
from app.runtime.cpu_affinity import AffinityError, pin_process, usable_cpus
from app.settings import Settings

log = logging.getLogger(__name__)
START_TIMEOUT = 60.0  # [s] for the child to load the cell and the memories
REQUEST_TIMEOUT = 5.0  # [s]
_ERRORS: dict[str, type[Exception]] = {
    "KinematicsError": KinematicsError,
    "MRANError": MRANError,
    "ValueError": ValueError,
    "KeyError": KeyError,
    "TypeError": TypeError,
    "RuntimeError": RuntimeError,
}


class ControlProcessError(Exception):
    """The control process did not start, died, or did not answer in time."""


class ControlProcess:
    """The child process and the channel to it."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.loop = LoopProxy(self)
        self.memory = MemoryProxy(self)
        self.writer = WriterProxy(self)
        self.params: dict[str, Any] = {}
        self._process: subprocess.Popen | None = None
        self._commands: Any = None
        self._events: Any = None
        self._send_lock = threading.Lock()
        self._request_lock = threading.Lock()
        self._ids = itertools.count(1)
        self._reader: threading.Thread | None = None
        self.alive = False
        self.exit_reason: str | None = None
        self._own_cpus: set[int] | None = None  # this process's CPUs before keeping off one

    @property
    def pid(self) -> int | None:
        """The child's process id (None before it starts)."""
        return self._process.pid if self._process is not None else None

    # -- life ---------------------------------------------------------------------------
    def start(self, timeout: float = START_TIMEOUT) -> None:
        """Start the child and wait until its loop runs.

        The child is a fresh interpreter (``python -m app.runtime.control_process``): it
        inherits none of this process's threads, locks or open connections, and it takes
        a CPU of its own when ``control_cpu`` is set (this process then keeps off it).
        """
        ours = [socket.socketpair() for _ in range(2)]
        theirs = [pair[1] for pair in ours]
        fds = [str(end.fileno()) for end in theirs]
        self._process = subprocess.Popen(
            [sys.executable, "-m", "app.runtime.control_process", *fds],
            pass_fds=[end.fileno() for end in theirs], stdin=subprocess.DEVNULL,
        )
        for end in theirs:
            end.close()
        self._commands, self._events = (Connection(pair[0].detach()) for pair in ours)
        try:
            self._commands.send(("settings", self.settings))
            ready = self._events.poll(timeout)
            message = self._events.recv() if ready else None
        except (EOFError, OSError):
            message = ("failed", f"it exited (code {self._process.poll()})")
        if message is None:
            self._process.kill()
            raise ControlProcessError(f"the control process did not start within {timeout:.0f} s")
        if message[0] == "failed":
            self._process.kill()
            raise ControlProcessError(f"the control process could not start: {message[1]}")
        facts = message[1]
        self.params = facts["params"]
        self.loop._accept(facts["snapshot"], facts["memory"])
        self.loop.operator = facts["snapshot"].operator
        self.loop.tool = facts["snapshot"].tool
        self.alive = True
        self._reader = threading.Thread(target=self._read_events, name="control-events", daemon=True)
        self._reader.start()
        self._keep_off_control_cpu()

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

    def restart(self, timeout: float = START_TIMEOUT) -> None:
        """Start a new child after the last one died (an e-stop reset does this).

        The operator, the tool and the controller's presence carry over; motion still
        needs the deadman released and pressed again, as after any halt.
        """
        if self.alive:
            raise ControlProcessError("the control process is running; nothing to restart")
        operator, tool, connected = self.loop.operator, self.loop.tool, self.loop.connected
        self.stop()
        self.exit_reason = None
        self.start(timeout)
        log.warning("control process restarted (pid %s)", self.pid)
        self.loop.set_operator(operator)
        if tool != self.loop.tool:
            self.loop.select_tool(tool)
        self.loop.set_controller_connected(connected)

    def stop(self, timeout: float = 10.0) -> None:
        """Halt and stop the child: it commits what is pending first."""
        if self._process is None:
            return
        if self.alive:
            try:
                self.request("stop", timeout=timeout)
            except ControlProcessError:
                log.warning("the control process did not answer the stop request")
        try:
            self._process.wait(timeout)
        except subprocess.TimeoutExpired:
            log.error("the control process did not stop; killing it")
            self._process.kill()
            self._process.wait(2.0)
        if self._reader is not None:
            self._reader.join(2.0)
        self._commands.close()
        self._events.close()
        self._release_cpus()

    def _read_events(self) -> None:
        while True:
            try:
                message = self._events.recv()
            except (EOFError, OSError):
                break
            if message[0] == "ack":
                self.loop._acknowledge(message[1], message[2])
            elif message[0] == "tick":
                self.loop._accept(*message[1:])
        self.alive = False
        exitcode = self._process.poll() if self._process is not None else None
        self.exit_reason = "the control process stopped" + (
            f" (exit code {exitcode})" if exitcode not in (None, 0) else "")
        self.loop._mark_stopped(self.exit_reason)

    # -- the channel --------------------------------------------------------------------
    def notify(self, name: str, *args: Any) -> None:
        """Send ``name(*args)`` to the child without waiting (dropped if it is gone)."""
        if not self.alive:
            return
        try:
            with self._send_lock:
                self._commands.send(("notify", name, *args))
        except (OSError, ValueError):
            log.warning("could not reach the control process")

    def request(self, name: str, *args: Any, timeout: float = REQUEST_TIMEOUT) -> Any:
        """Run ``name(*args)`` in the child and return its value (or raise its error)."""
        if not self.alive:
            raise ControlProcessError(self.exit_reason or "the control process is not running")
        with self._request_lock:
            request_id = next(self._ids)
            try:
                with self._send_lock:
                    self._commands.send(("request", request_id, name, *args))
                while True:
                    if not self._commands.poll(timeout):
                        raise ControlProcessError(f"the control process did not answer {name!r} "
                                                  f"within {timeout:g} s")
                    answer = self._commands.recv()
                    if answer[1] == request_id:
                        break  # older answers belong to requests that timed out
            except (EOFError, OSError) as error:
                raise ControlProcessError(f"the control process is gone ({error})") from None
        if answer[0] == "ok":
            return answer[2]
        kind, text = answer[2], answer[3]
        raise _ERRORS.get(kind, RuntimeError)(text)


class LoopProxy:
    """The loop's face: the same calls as :class:`app.loop.control_loop.ControlLoop` makes
    available to the service."""

    def __init__(self, process: ControlProcess) -> None:
        self._process = process
        self.snapshot: LoopSnapshot | None = None
        self.operator = "admin"  # the service decides whose memories the loop serves
        self.tool = ""
        self._memory_state: tuple[int, tuple[str, str], MemoryFacts] | None = None  # tick, key
        self._changed_at_tick = -1  # snapshots up to this tick predate a memory change
        self._ack_listeners: list[Callable[[int, int], None]] = []
        self.connected = False  # whether a controlling connection is present

    def _accept(self, snapshot: LoopSnapshot, facts: MemoryFacts) -> None:
        self._memory_state = (snapshot.tick, (snapshot.operator, snapshot.tool), facts)
        self.snapshot = snapshot

    def _acknowledge(self, seq: int, tick: int) -> None:
        for listener in list(self._ack_listeners):
            listener(seq, tick)

    def _mark_stopped(self, reason: str) -> None:
        if self.snapshot is not None:
            stopped = Decision(mode="estop", halt_reason=reason, joystick=NEUTRAL)
            self.snapshot = dataclasses.replace(self.snapshot, decision=stopped)

    def memory_state(self, operator: str, tool: str) -> MemoryFacts | None:
        """The key's memory facts as of the latest snapshot, if it is that snapshot's key
        and no change made since through the proxy predates it."""
        state = self._memory_state
        if state is None or state[1] != (operator, tool) or state[0] <= self._changed_at_tick:
            return None
        return state[2]

    def _changed(self, answer: tuple[Any, int]) -> Any:
        """Note the tick of a memory change made in the child; return its value."""
        value, tick = answer
        self._changed_at_tick = max(self._changed_at_tick, tick)
        return value

    @property
    def running(self) -> bool:
        """Whether the child's loop runs."""
        return self._process.alive

    def submit_input(self, sample: InputSample) -> None:
        """Hand the latest joystick input to the loop."""
        self._process.notify("input", sample)

    def set_controller_connected(self, connected: bool) -> None:
        """Whether a controlling connection is present (a drop halts at once)."""
        self.connected = connected
        self._process.notify("connected", connected)

    def set_operator(self, operator: str) -> None:
        """Serve ``operator``'s memories from the next tick on."""
        self.operator = operator
        self._process.notify("operator", operator)

    def select_tool(self, tool: str) -> None:
        """Mount ``tool`` (refused while the robots move); returns once a snapshot shows it
        (or after half a second), so that a state read next sees the new tool."""
        _, tick = self._process.request("select_tool", tool)
        self.tool = tool
        deadline = time.monotonic() + 0.5
        while time.monotonic() < deadline and self._process.alive:
            snapshot = self.snapshot
            if snapshot is not None and snapshot.tick > tick:
                return
            time.sleep(0.002)

    def estop(self, reason: str = "e-stop", by: str | None = None) -> None:
        """Latch an e-stop (``by``: who). Sent at once, as a notification: it never waits
        for a request in flight (a reload, an import), and the child's command reader
        applies it in order; the snapshots then say ``estop`` (nothing to send if the
        control process is gone: nothing drives the robots then)."""
        self._process.notify("estop", reason, by)

    def reset_estop(self, by: str | None = None) -> bool:
        """Release the e-stop latch (``by``: who); False if there was none."""
        return self._process.request("reset_estop", by)

    def timing(self) -> dict[str, float]:
        """The loop's timing figures."""
        return self._process.request("timing")

    def reset_timing(self) -> None:
        """Start the timing figures afresh."""
        self._process.request("reset_timing")

    def add_ack_listener(self, listener: Callable[[int, int], None]) -> None:
        """Call ``listener(seq, tick)`` (from the reader thread) when input ``seq`` is applied."""
        self._ack_listeners.append(listener)

    def remove_ack_listener(self, listener: Callable[[int, int], None]) -> None:
        """Stop calling ``listener``."""
        if listener in self._ack_listeners:
            self._ack_listeners.remove(listener)


class MemoryProxy:
    """The memories' face: the calls of :class:`app.learning.PreferenceMemory` the service
    makes (training happens only in the child's loop)."""

    def __init__(self, process: ControlProcess) -> None:
        self._process = process

    @property
    def params(self) -> dict[str, Any]:
        """The M-RAN parameters every memory is made with."""
        return self._process.params

    def keys(self) -> list[tuple[str, str]]:
        """The (operator, tool) keys that have a network."""
        return [tuple(key) for key in self._process.request("keys")]

    def revision(self, operator: str, tool: str) -> int:
        """The key's revision (grows with every change; from the latest snapshot when it is
        the live key)."""
        known = self._process.loop.memory_state(operator, tool)
        return known.revision if known is not None else self._process.request(
            "revision", operator, tool)

    def network(self, operator: str, tool: str) -> MRAN:
        """A copy of the key's network."""
        return self._process.request("network", operator, tool)

    def n_units(self, operator: str, tool: str) -> int:
        """Units of the key's network (from the latest snapshot when it is the live key)."""
        known = self._process.loop.memory_state(operator, tool)
        return known.units if known is not None else self._process.request(
            "n_units", operator, tool)

    def calc(self, operator: str, tool: str, p: Sequence[float]) -> float:
        """The learned zoom offset [m] at ``p``."""
        return self._process.request("calc", operator, tool, list(map(float, p)))

    def load(self, operator: str, tool: str, state: dict[str, Any], *,
             revision: int | None = None) -> None:
        """Replace the key's network by a saved state (validated in the child too)."""
        self._process.loop._changed(self._process.request("load", operator, tool, state, revision))

    def forget(self, operator: str, tool: str) -> int:
        """Drop the key's network; returns the new revision."""
        return self._process.loop._changed(self._process.request("forget", operator, tool))


class WriterProxy:
    """The memory writer's face: which revisions are in the database."""

    def __init__(self, process: ControlProcess) -> None:
        self._process = process

    def committed_revision(self, operator: str, tool: str) -> int:
        """Latest committed revision of the key (from the latest snapshot when live)."""
        known = self._process.loop.memory_state(operator, tool)
        if known is not None:
            return known.committed_revision
        return self._process.request("committed_revision", operator, tool)

    def set_committed(self, operator: str, tool: str, revision: int) -> None:
        """Report ``revision`` as the committed one (a revision committed elsewhere)."""
        self._process.loop._changed(
            self._process.request("set_committed", operator, tool, revision))

    def reload(self, operator: str, tool: str) -> int:
        """Load the key's stored memory into the live one (after an import or a forget);
        returns once the loop uses it, with the committed revision."""
        return self._process.loop._changed(self._process.request("reload", operator, tool))
