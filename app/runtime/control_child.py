"""The control core's process: what runs in the child that
:class:`app.runtime.process_control.ProcessControl` starts.

The control loop must keep a 4 ms period at 250 Hz. In the web server's process it shares
one GIL with the event loop, the JSON and pydantic work of every message, the 3D scene
and the database sync, and a tick waits whenever one of them holds it. Here the child
runs only the loop, the memories it trains and their sync, and talks to the service
over two one-way pipes of :mod:`multiprocessing`:

- ``commands`` (service to child): the boundary's notices as they are, and questions
  wrapped in :class:`~app.runtime.control_envelopes.Asked` with an id;
- ``events`` (child to service): :class:`Ready` (or :class:`Failed`) once, then, from a
  publisher thread, :class:`InputApplied` as soon as a tick has applied an input and
  :class:`CoreState` (every tick that acknowledges input, and at least every
  :data:`PUBLISH_INTERVAL`), and :class:`Answered` / :class:`Refused` for
  each question (a reload, which waits for the database, is answered from the sync's
  thread when done, so that input keeps flowing meanwhile).

When the service's process ends, even killed, the command pipe reaches its end of file:
the child halts the robots, commits what is pending and exits. SIGINT is ignored (a
Ctrl-C reaches the whole process group, and the service stops the child itself); SIGTERM
stops it the same careful way.
"""

from __future__ import annotations

import functools
import logging
import os
import signal
import sys
import threading
import time
from collections import deque
from concurrent.futures import Future
from multiprocessing.connection import Connection

import numpy as np

from app.kinematics import CellModel, load_cell_description
from app.loop.control_loop import LoopSnapshot
from app.runtime.control_core import ControlCore, as_control_error, build_control_core
from app.runtime.control_envelopes import Answered, Asked, Failed, InputApplied, Ready, Refused
from app.runtime.control_port import CoreError, CoreState, StopCore
from app.scheduling.cpu_affinity import pin_process
from app.settings import Settings
from app.store.database import make_engine
from app.store.repository import Repository

log = logging.getLogger(__name__)
PUBLISH_INTERVAL = 0.008  # [s] longest time between two published snapshots (125 Hz)
ACK_BACKLOG = 256  # acknowledgements kept while the service reads nothing (the newest)
SWITCH_INTERVAL = 0.0002  # [s] longest a thread keeps the GIL while another waits


class EventSender:
    """The child's end of the events pipe, shared by its threads."""

    def __init__(self, events: Connection) -> None:
        self._events = events
        self._lock = threading.Lock()

    def send(self, message: object) -> bool:
        """Send one message; False once the service is gone."""
        try:
            with self._lock:
                self._events.send(message)
        except (OSError, ValueError):
            return False
        return True


class SnapshotPublisher:
    """Sends the loop's states to the service from a thread of its own.

    The loop only sets an event after each tick, and queues its acknowledgements; pickling
    and sending happen here, while the loop sleeps to its next deadline. The loop thread
    never writes to the pipe: a web server that reads its end late (starved of the CPU)
    fills it, and a write would then stall the loop, and the robots with it.
    """

    def __init__(self, core: ControlCore, sender: EventSender) -> None:
        self.core = core
        self.sender = sender
        self._wake = threading.Event()
        self._stop = threading.Event()
        # (seq, tick) of the inputs applied, to be sent; the oldest are dropped while the
        # service reads nothing (deque's append and popleft are atomic).
        self._acks: deque[tuple[int, int]] = deque(maxlen=ACK_BACKLOG)
        self._thread = threading.Thread(target=self._run, name="snapshot-publisher", daemon=True)

    def wake(self, _snapshot: LoopSnapshot) -> None:
        """Called by the loop thread after each tick: returns at once."""
        self._wake.set()

    def acknowledge(self, seq: int, tick: int) -> None:
        """Called by the loop thread when input ``seq`` is applied: returns at once. The
        few bytes go out ahead of the next snapshot, so that the console's round trip
        does not wait for one."""
        self._acks.append((seq, tick))
        self._wake.set()

    def start(self) -> None:
        """Start publishing."""
        self._thread.start()

    def stop(self) -> None:
        """Publish the last state and stop."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        last_tick, last_seq, last_sent = -1, None, 0.0
        while True:
            self._wake.wait(0.1)
            self._wake.clear()
            while self._acks:
                if not self.sender.send(InputApplied(*self._acks.popleft())):
                    return
            snapshot = self.core.loop.snapshot
            stopping = self._stop.is_set()
            if snapshot is not None and snapshot.tick != last_tick:
                now = time.monotonic()
                if stopping or snapshot.seq_ack != last_seq or now - last_sent >= PUBLISH_INTERVAL:
                    state = CoreState(
                        snapshot,
                        self.core.memory_facts(snapshot.operator, snapshot.tool),
                        self.core.recording_facts(),
                    )
                    if not self.sender.send(state):
                        return
                    last_tick, last_seq, last_sent = snapshot.tick, snapshot.seq_ack, now
            if stopping:
                return


def run(
    settings: Settings, resume: tuple[np.ndarray, np.ndarray] | None, commands: Connection, events: Connection
) -> None:
    """The child's entry point: build the core, run it, carry out the service's commands
    until it stops the child or goes away."""
    # Ctrl+C and SIGTERM reach the whole process group (a terminal, `timeout`, systemd):
    # the service runs the stop sequence (halt, the robots' clean RSI stop, commit) and asks
    # this process to stop; a signal of its own would cut that sequence short.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    # The publisher, the command reader and the memory sync share this process's GIL with the
    # loop: a short switch interval hands it back to the loop soon after its sleep ends.
    sys.setswitchinterval(SWITCH_INTERVAL)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s control: %(message)s")
    sender = EventSender(events)
    try:
        if settings.control_cpu is not None:  # before any thread starts: they inherit it
            pin_process({settings.control_cpu})
            log.info("pinned to CPU %d", settings.control_cpu)
        repository = Repository(make_engine(settings.resolved_database_url))
        cell = CellModel(load_cell_description(settings.cell_file))
        core = build_control_core(settings, repository, cell, resume)
    except Exception as error:  # the service reports it and does not start
        sender.send(Failed(f"{type(error).__name__}: {error}"))
        return
    snapshot = core.loop.latest
    sender.send(
        Ready(
            CoreState(snapshot, core.memory_facts(snapshot.operator, snapshot.tool), core.recording_facts())
        )
    )
    publisher = SnapshotPublisher(core, sender)
    core.loop.add_tick_listener(publisher.wake)
    core.loop.add_ack_listener(publisher.acknowledge)
    core.start()
    publisher.start()
    try:
        _carry_out(core, commands, sender)
    finally:
        core.stop()
        publisher.stop()
        events.close()
    # The stop sequence is done: the robots stopped, the memories committed, the recording
    # finished. End now, without the interpreter's exit: its handlers (a library's atexit,
    # multiprocessing joining children) once held this process past the service's wait.
    log.info("control process stopped")
    logging.shutdown()
    os._exit(0)


def _carry_out(core: ControlCore, commands: Connection, sender: EventSender) -> None:
    """Carry out the service's commands until :class:`StopCore` or the end of the pipe."""
    while True:
        try:
            message = commands.recv()
        except (EOFError, OSError):
            log.warning("the service's process is gone: halting and committing")
            return
        if not isinstance(message, Asked):
            try:
                core.apply(message)
            except CoreError as error:  # a fault is logged with its trace where it is converted
                log.warning("notice %s not carried out: %s", type(message).__name__, error.message)
            except Exception:  # a bad notice must not stop the loop's process
                log.exception("notice %r failed", message)
            continue
        try:
            value = core.apply(message.question)
        except CoreError as error:
            answer: object = Refused(message.id, error)
        else:
            if isinstance(value, Future):  # answered when done, from the thread that ends it
                value.add_done_callback(functools.partial(_send_answer, core, sender, message))
                continue
            answer = Answered(message.id, value, core.loop.latest.tick)
        if not sender.send(answer) or isinstance(message.question, StopCore):
            return


def _send_answer(core: ControlCore, sender: EventSender, asked: Asked, done: Future) -> None:
    """Send the answer of ``asked`` once its future ``done`` is (from the thread that ends it)."""
    sender.send(_answer_of(core, asked, done))


def _answer_of(core: ControlCore, asked: Asked, done: Future) -> Answered | Refused:
    error = done.exception()
    if error is not None:
        return Refused(asked.id, as_control_error(error))
    return Answered(asked.id, done.result(), core.loop.latest.tick)
