"""The fixed-rate control thread: safety, Algorithm 1 and the cell, every tick.

The loop never waits on the network, the database or the 3D scene. Input arrives
through :meth:`ControlLoop.submit_input` (a single latest-value slot: newer input
replaces older), requests through a bounded queue, and each tick publishes an immutable
:class:`LoopSnapshot` by reference; acknowledgements of applied input go to listeners
that must return at once (the websocket hands them to its event loop).
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from app.loop.correction_recorder import CorrectionRecorder
from app.loop.errors import LoopBusyError, MovingError
from app.loop.learning_camera import LearningCamera, TickReport
from app.loop.loop_timing import LoopTimingFigures
from app.loop.safety import Decision, InputSample, SafetySupervisor
from app.scheduling.realtime import take_realtime_priority

log = logging.getLogger(__name__)
T = TypeVar("T")
COMPUTE_HISTORY = 10_000  # ticks kept for the loop's timing figures
VISIBLE_WINDOW_S = 60.0  # [s] the window of the visible share in the state


@dataclass(frozen=True)
class LoopSnapshot:
    """The loop's state after one tick, shared read-only with other threads."""

    tick: int
    time: float  # [s] since the loop started
    report: TickReport
    decision: Decision
    seq_ack: int  # last input applied (-1: none)
    input_received_at: float | None  # [s] monotonic
    operator: str
    tool: str
    late_ticks: int
    worst_lateness: float  # [s]
    compute_time: float  # [s] of this tick
    estop_by: str | None = None  # who latched the last e-stop (None: the system or nobody)
    estop_reset_by: str | None = None  # who reset it (None while latched or never reset)
    links: dict | None = None  # each robot's link figures ("fr", "gr"; see LinkMonitor)
    visible_share: float = 1.0  # share of the last minute's ticks with the tool visible
    holds: int = 0  # holds on late input since the loop started (SafetySupervisor.holds)


def spin_until(wake: float, clock: Callable[[], float]) -> None:
    """Busy-wait until ``clock() >= wake`` [s], yielding the CPU (and the GIL) on every turn.

    A core that idles between ticks loses its caches and branch history (on a VM the
    idle vCPU exits to the host): the next step then runs slower than back to back
    (docs/performance.md, "Sleeping or spinning").
    Spinning keeps the core busy; ``sched_yield`` lets any other runnable thread of the
    same core run in the meantime, so the cost is only that the core never idles.
    """
    while clock() < wake:
        os.sched_yield()


class ControlLoop:
    """Runs :class:`LearningCamera` at a fixed rate in its own thread."""

    def __init__(
        self,
        camera: LearningCamera,
        supervisor: SafetySupervisor,
        rate_hz: float,
        operator: str,
        tool: str,
        recorder: CorrectionRecorder | None = None,
        realtime_priority: int = 0,
        spin: bool = False,
    ) -> None:
        self.camera = camera
        self.realtime_priority = realtime_priority  # SCHED_FIFO priority of the thread (0: off)
        self.spin = spin  # busy-wait between ticks instead of sleeping
        self.recorder = recorder
        self.supervisor = supervisor
        self.period = 1.0 / rate_hz  # [s]
        self.operator = operator
        self.tool = tool
        self._latest_input: InputSample | None = None
        self._releases = 0  # inputs received with the deadman released
        self._controller_connected = False
        self._requests: queue.Queue[tuple[Callable[[], Any], Future]] = queue.Queue(maxsize=64)
        self._ack_listeners: list[Callable[[int, int], None]] = []
        self._tick_listeners: list[Callable[[LoopSnapshot], None]] = []
        self._session_listeners: list[Callable[[str, str], object]] = []
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.snapshot: LoopSnapshot | None = None
        #: Each robot's link figures, replaced whole by a LinkMonitor (None: not watched).
        self.links: dict | None = None
        self.late_ticks = 0
        self.worst_lateness = 0.0
        self.consecutive_misses = 0
        self.ticks = 0
        self._thread_tick_at: float | None = None  # [s] monotonic, of the thread's last tick
        self._compute = np.zeros(COMPUTE_HISTORY)  # [s] ring of the latest ticks' compute
        self._compute_cpu = np.zeros(COMPUTE_HISTORY)  # [s] the same, thread CPU time
        # Whether the tool was visible, over the last minute of ticks (a ring and its count).
        self._visible = np.zeros(max(1, round(VISIBLE_WINDOW_S * rate_hz)), dtype=bool)
        self._visible_count = 0
        self.camera.controller.select_tool(tool)
        self._tick()  # a first snapshot, before the thread runs

    # -- inputs from other threads ------------------------------------------------------
    def submit_input(self, sample: InputSample) -> None:
        """Hand the latest joystick input to the loop (replaces any older one); input with
        a ``seq`` older than the latest one's is ignored."""
        latest = self._latest_input
        if latest is not None and sample.seq < latest.seq:
            return
        if not sample.joystick.deadman:
            self._releases += 1
        self._latest_input = sample

    def set_controller_connected(self, connected: bool) -> None:
        """Whether a controlling connection is present (a drop halts at once, and the
        next controller must release and press the deadman, even if its first input
        comes before the loop has ticked without one)."""
        self._controller_connected = connected
        if not connected:
            self._latest_input = None
            self.supervisor.require_rearm(None, self._releases)

    def require_rearm(self, cause: str) -> None:
        """Halt at the next tick until the deadman is released and pressed, naming
        ``cause`` (call it from the thread that submits the input, in order with it)."""
        self.supervisor.require_rearm(cause, self._releases)

    def add_ack_listener(self, listener: Callable[[int, int], None]) -> None:
        """Call ``listener(seq, tick)`` from the loop thread when input ``seq`` is applied."""
        self._ack_listeners.append(listener)

    def remove_ack_listener(self, listener: Callable[[int, int], None]) -> None:
        """Stop calling ``listener``."""
        if listener in self._ack_listeners:
            self._ack_listeners.remove(listener)

    @property
    def latest(self) -> LoopSnapshot:
        """The latest snapshot (there is one from construction on: the constructor ticks)."""
        snapshot = self.snapshot
        assert snapshot is not None  # ticked once in __init__
        return snapshot

    def add_tick_listener(self, listener: Callable[[LoopSnapshot], None]) -> None:
        """Call ``listener(snapshot)`` from the loop thread after every tick (it must
        return at once: set an event, never block)."""
        self._tick_listeners.append(listener)

    def add_session_listener(self, listener: Callable[[str, str], object]) -> None:
        """Call ``listener(operator, tool)`` when an operator takes the loop or a tool is
        mounted (from the caller's thread, or the loop thread: it must return at once)."""
        self._session_listeners.append(listener)

    def _session_changed(self) -> None:
        for listener in self._session_listeners:
            listener(self.operator, self.tool)

    def set_operator(self, operator: str) -> None:
        """Serve ``operator``'s memories from the next tick on (an operator took control)."""
        self.operator = operator
        self._session_changed()

    def select_tool(self, tool: str) -> None:
        """Mount ``tool`` between two ticks; refused while the robots move.

        Raises:
            MovingError: the robots are moving (a tool change needs a halt).
            KinematicsError: the cell has no such tool.
        """

        def change() -> None:
            if self.snapshot is not None and self.snapshot.decision.move:
                raise MovingError("the robots are moving: release the deadman to change tools")
            self.camera.controller.select_tool(tool)
            self.tool = tool
            self._session_changed()

        self.call(change)

    def set_links(self, links: dict) -> None:
        """The robots' latest link figures, shown from the next snapshot on."""
        self.links = links

    def reset_estop(self, by: str | None = None) -> Future[bool]:
        """Release the e-stop latch (motion still needs the deadman re-pressed): a Future
        of whether one was latched. ``by`` is the operator who reset it. A robot's refused-command fault is
        cleared with it (a lost link clears only by a new session of its own).

        Runs between two ticks, as a tool change does: a reset taken in the middle of one
        would show in its snapshot as reset (``estop_reset_by``) beside the decision of
        the e-stop it released, and the web side would read that state as confirming
        the next e-stop.
        """

        def release() -> bool:
            controller = self.camera.controller
            for driver in (controller.fr_driver, controller.gr_driver):
                driver.clear_fault()
            return self.supervisor.reset_estop(by)

        return self.between_ticks(release)

    def between_ticks(self, function: Callable[[], T]) -> Future[T]:
        """Run ``function`` in the loop thread between two ticks, without waiting for it:
        a Future of its result (at once when no thread runs the loop).

        Raises:
            LoopBusyError: 64 requests already wait for the next tick.
        """
        future: Future[T] = Future()
        if self._thread is None or not self._thread.is_alive():
            try:
                future.set_result(function())
            except Exception as error:
                future.set_exception(error)
            return future
        try:
            self._requests.put_nowait((function, future))
        except queue.Full:
            raise LoopBusyError("the control loop has 64 requests waiting for its next tick") from None
        return future

    def call(self, function: Callable[[], T], timeout: float = 2.0) -> T:
        """Run ``function`` in the loop thread between ticks and return its result
        (waiting at most ``timeout`` [s] for it)."""
        return self.between_ticks(function).result(timeout=timeout)

    def estop(self, reason: str = "e-stop", by: str | None = None) -> None:
        """Latch an e-stop (takes effect at the next tick); ``by`` is the operator who
        latched it (None: the system)."""
        self.supervisor.estop(reason, by)

    def timing(self) -> LoopTimingFigures:
        """Compute time of the latest ticks (up to 10 000) and the late-tick count."""
        kept = min(self.ticks, COMPUTE_HISTORY)
        recent = self._compute[:kept] * 1000.0
        p50, p99, worst = np.percentile(recent, [50, 99, 100]) if kept else (0.0, 0.0, 0.0)
        cpu = self._compute_cpu[:kept] * 1000.0
        cpu_p50, cpu_p99 = np.percentile(cpu, [50, 99]) if kept else (0.0, 0.0)
        return LoopTimingFigures(
            ticks=self.ticks,
            late_ticks=self.late_ticks,
            late_ratio=self.late_ticks / max(self.ticks, 1),
            worst_lateness_ms=self.worst_lateness * 1000.0,
            compute_p50_ms=float(p50),
            compute_p99_ms=float(p99),
            compute_max_ms=float(worst),
            compute_cpu_p50_ms=float(cpu_p50),
            compute_cpu_p99_ms=float(cpu_p99),
            rate_hz=1.0 / self.period,
        )

    def reset_timing(self) -> None:
        """Start the timing figures afresh."""
        self.ticks = 0
        self.late_ticks = 0
        self.worst_lateness = 0.0

    # -- the thread ---------------------------------------------------------------------
    def start(self) -> None:
        """Start the thread."""
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="control-loop", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread (the robots are left halted by the last ticks)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    @property
    def running(self) -> bool:
        """Whether the thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        if self.realtime_priority > 0:
            self._raise_priority()
        clock = time.perf_counter
        self._thread_tick_at = None  # the first tick measures no gap
        start = clock()
        deadline = start + self.period
        while not self._stop.is_set():
            wake = deadline - self.period
            if self.spin:
                spin_until(wake, clock)
            elif (delay := wake - clock()) > 0:
                time.sleep(delay)
            try:
                self._serve_requests()
                self._tick(start)
            except Exception:  # a bug must stop motion, not kill the thread silently
                log.exception("control tick failed; latching an e-stop")
                self.supervisor.estop("internal error in the control loop")
            finished = clock()
            lateness = finished - deadline
            if lateness > 0.0:
                self.late_ticks += 1
                self.consecutive_misses += 1
                self.worst_lateness = max(self.worst_lateness, lateness)
                # Skip the slots already missed rather than bursting to catch up.
                deadline += self.period * (1 + int(lateness / self.period))
            else:
                self.consecutive_misses = 0
                deadline += self.period

    def _raise_priority(self) -> None:
        """Run this thread under SCHED_FIFO, ahead of every normal thread (needs
        CAP_SYS_NICE, or root, or a systemd unit's ``CPUSchedulingPolicy=fifo``)."""
        error = take_realtime_priority(self.realtime_priority)
        if error is not None:
            log.warning(
                "control loop: could not take real-time priority %d (%s); running with normal scheduling",
                self.realtime_priority,
                error,
            )
        else:
            log.info("control loop: SCHED_FIFO priority %d", self.realtime_priority)

    def _serve_requests(self) -> None:
        while True:
            try:
                function, future = self._requests.get_nowait()
            except queue.Empty:
                return
            try:
                future.set_result(function())
            except Exception as error:  # the caller gets it; the loop goes on
                future.set_exception(error)

    def _tick(self, start: float | None = None) -> None:
        began = time.perf_counter()
        began_cpu = time.thread_time()
        now = time.monotonic()
        gap = 0.0  # [s] since the thread's last tick (a tick by hand measures none)
        if start is not None:
            if self._thread_tick_at is not None:
                gap = now - self._thread_tick_at
            self._thread_tick_at = now
        latest = self._latest_input
        controller = self.camera.controller
        robot_fault = controller.fr_driver.fault or controller.gr_driver.fault
        decision = self.supervisor.evaluate(
            now,
            latest,
            self._controller_connected,
            self.consecutive_misses,
            self._releases,
            robot_fault,
            gap,
        )
        operator, tool = self.operator, self.tool
        report = self.camera.tick(decision.joystick, operator, tool, move=decision.move, learn=decision.move)
        if self.recorder is not None:
            trained = report.trained or any(report.view_trained)  # zoom or viewpoint
            revision = self.camera.memory.revision(operator, tool) if trained else 0
            self.recorder.record(
                report, operator, tool, decision.joystick.zoom, revision, now, halted=not decision.move
            )
        previous = self.snapshot
        seq_ack = latest.seq if latest is not None else (previous.seq_ack if previous else -1)
        tick = previous.tick + 1 if previous else 0
        slot = self.ticks % self._visible.size
        seen = bool(report.cell.visible)
        self._visible_count += int(seen) - int(self._visible[slot])
        self._visible[slot] = seen
        compute_cpu = time.thread_time() - began_cpu  # within the wall interval: never more
        compute = time.perf_counter() - began
        self.snapshot = LoopSnapshot(
            tick=tick,
            time=began - start if start is not None else 0.0,
            report=report,
            decision=decision,
            seq_ack=seq_ack,
            input_received_at=latest.received_at if latest is not None else None,
            operator=operator,
            tool=tool,
            late_ticks=self.late_ticks,
            worst_lateness=self.worst_lateness,
            compute_time=compute,
            estop_by=self.supervisor.estop_by,
            estop_reset_by=self.supervisor.estop_reset_by,
            links=self.links,
            visible_share=self._visible_count / min(self.ticks + 1, self._visible.size),
            holds=self.supervisor.holds,
        )
        self._compute[self.ticks % COMPUTE_HISTORY] = compute
        self._compute_cpu[self.ticks % COMPUTE_HISTORY] = compute_cpu
        self.ticks += 1
        if latest is not None and (previous is None or previous.seq_ack != latest.seq):
            for listener in list(self._ack_listeners):
                listener(latest.seq, tick)
        for tick_listener in self._tick_listeners:
            tick_listener(self.snapshot)
