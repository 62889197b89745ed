"""The control core in a process of its own: the child side.

The control loop must keep a 4 ms period at 250 Hz. In the web server's process it shares
one GIL with the event loop, the JSON and pydantic work of every message, the 3D scene
and the database writer, and a tick waits whenever one of them holds it. Here the child
process runs only the loop, the memories it trains and their writer; the service's
process talks to it over two pipes:

- ``commands`` (both ways): the service sends ``("notify", name, *args)`` (input, the
  controller's presence, the operator: no answer) and ``("request", id, name, *args)``,
  answered by ``("ok", id, value)`` or ``("error", id, kind, message)`` (a request that
  waits for the database, ``reload``, is answered from the writer's thread when done, so
  that input keeps flowing meanwhile);
- ``events`` (child to service): ``("ready", facts)`` once, then ``("ack", seq, tick)``
  from the loop thread as soon as a tick has applied input ``seq``, and ``("tick",
  snapshot, MemoryFacts)`` from a publisher thread (every tick that
  acknowledges input, and at least every :data:`PUBLISH_INTERVAL`); or ``("failed",
  message)`` if the core could not be built.

When the service's process ends, even killed, the command pipe reaches its end of file:
the child halts the robots, commits what is pending and exits. SIGINT is ignored (a
Ctrl-C reaches the whole process group, and the service stops the child itself); SIGTERM
stops it the same careful way. The service starts it with :func:`main`.
"""

from __future__ import annotations

import logging
import signal
import sys
import threading
import time
from concurrent.futures import Future
from multiprocessing.connection import Connection
from typing import Any, NamedTuple

from app.kinematics import CellModel, load_cell_description
from app.loop.control_loop import ControlLoop, LoopSnapshot
from app.runtime.control_core import ControlCore, build_control_core
from app.runtime.cpu_affinity import pin_process
from app.settings import Settings
from app.store.database import make_engine
from app.store.repository import Repository

log = logging.getLogger(__name__)
PUBLISH_INTERVAL = 0.008  # [s] longest time between two published snapshots (125 Hz)
SWITCH_INTERVAL = 0.0002  # [s] longest a thread keeps the GIL while another waits


class MemoryFacts(NamedTuple):
    """What the service shows of the live key's memory, sent with each snapshot."""

    units: int
    revision: int  # grows with every change in the loop's process
    committed_revision: int  # the latest one in the database


def memory_facts(core: ControlCore, operator: str, tool: str) -> MemoryFacts:
    """The memory facts of one key."""
    return MemoryFacts(core.memory.n_units(operator, tool), core.memory.revision(operator, tool),
                       core.writer.committed_revision(operator, tool))


class SnapshotPublisher:
    """Sends the loop's snapshots to the service from a thread of its own.

    The loop only sets an event after each tick; pickling and sending happen here,
    while the loop sleeps to its next deadline.
    """

    def __init__(self, core: ControlCore, events: Connection) -> None:
        self.core = core
        self.events = events
        self._send_lock = threading.Lock()  # the loop thread sends acks on the same pipe
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="snapshot-publisher", daemon=True)

    def wake(self, _snapshot: LoopSnapshot) -> None:
        """Called by the loop thread after each tick: returns at once."""
        self._wake.set()

    def acknowledge(self, seq: int, tick: int) -> None:
        """Called by the loop thread when input ``seq`` is applied: a few bytes, sent at
        once, so that the console's round trip does not wait for a snapshot."""
        self._send(("ack", seq, tick))

    def _send(self, message: tuple) -> bool:
        try:
            with self._send_lock:
                self.events.send(message)
        except (OSError, ValueError):  # the service is gone
            return False
        return True

    def start(self) -> None:
        """Start publishing."""
        self._thread.start()

    def stop(self) -> None:
        """Publish the last snapshot and stop."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        last_tick, last_seq, last_sent = -1, None, 0.0
        while True:
            self._wake.wait(0.1)
            self._wake.clear()
            snapshot = self.core.loop.snapshot
            stopping = self._stop.is_set()
            if snapshot is not None and snapshot.tick != last_tick:
                now = time.monotonic()
                if stopping or snapshot.seq_ack != last_seq or now - last_sent >= PUBLISH_INTERVAL:
                    facts = memory_facts(self.core, snapshot.operator, snapshot.tool)
                    if not self._send(("tick", snapshot, facts)):
                        return
                    last_tick, last_seq, last_sent = snapshot.tick, snapshot.seq_ack, now
            if stopping:
                return


def _requests(core: ControlCore) -> dict[str, Any]:
    """What the service may ask of the core, by name."""
    loop, memory, writer = core.loop, core.memory, core.writer

    def then_tick(change: Any) -> Any:
        """``change``, answered with its value and the loop's tick after it: snapshots of
        later ticks show the change (see ``LoopProxy.memory_state``)."""
        def changed(*args: Any) -> tuple[Any, int]:
            value = change(*args)
            return value, loop.snapshot.tick
        return changed

    return {
        "estop": loop.estop,
        "reset_estop": loop.reset_estop,
        "select_tool": then_tick(loop.select_tool),
        "timing": loop.timing,
        "reset_timing": loop.reset_timing,
        "keys": memory.keys,
        "revision": memory.revision,
        "network": memory.network,
        "n_units": memory.n_units,
        "calc": memory.calc,
        "load": then_tick(lambda operator, tool, state, revision=None: memory.load(
            operator, tool, state, revision=revision)),
        "forget": then_tick(memory.forget),
        "committed_revision": writer.committed_revision,
        "set_committed": then_tick(writer.set_committed),
        "reload": lambda operator, tool: _then_tick_later(writer.request_reload(operator, tool), loop),
        "stop": lambda: None,
    }


def _then_tick_later(pending: Future, loop: ControlLoop) -> Future:
    """A future of ``(value, tick)`` once ``pending`` is done: the loop's tick then, as
    ``then_tick`` answers a change made at once."""
    answer: Future = Future()

    def finished(done: Future) -> None:
        error = done.exception()
        if error is not None:
            answer.set_exception(error)
        else:
            answer.set_result((done.result(), loop.snapshot.tick))

    pending.add_done_callback(finished)
    return answer


def _notifications(core: ControlCore) -> dict[str, Any]:
    """What the service tells the core without waiting for an answer, by name."""
    loop = core.loop
    return {
        "input": loop.submit_input,
        "connected": loop.set_controller_connected,
        "operator": loop.set_operator,
        # An e-stop is a notification: it never queues behind a request in flight.
        "estop": lambda reason, by=None: loop.estop(reason, by=by),
    }


def _raise_exit(_signum: int, _frame: object) -> None:
    raise SystemExit(0)


def serve(settings: Settings, commands: Connection, events: Connection) -> None:
    """Build the core, run it, answer the service until it stops the child or goes away."""
    # The publisher, the command reader and the writer share this process's GIL with the
    # loop: a short switch interval hands it back to the loop soon after its sleep ends.
    sys.setswitchinterval(SWITCH_INTERVAL)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s control: %(message)s")
    try:
        if settings.control_cpu is not None:  # before any thread starts: they inherit it
            pin_process({settings.control_cpu})
            log.info("pinned to CPU %d", settings.control_cpu)
        repository = Repository(make_engine(settings.resolved_database_url))
        cell = CellModel(load_cell_description(settings.cell_file))
        core = build_control_core(settings, repository, cell)
    except Exception as error:  # the service reports it and does not start
        events.send(("failed", f"{type(error).__name__}: {error}"))
        return
    loop = core.loop
    snapshot = loop.snapshot
    events.send(("ready", {
        "snapshot": snapshot,
        "memory": memory_facts(core, snapshot.operator, snapshot.tool),
        "params": dict(core.memory.params),
    }))
    publisher = SnapshotPublisher(core, events)
    loop.add_tick_listener(publisher.wake)
    loop.add_ack_listener(publisher.acknowledge)
    core.start()
    publisher.start()
    requests, notifications = _requests(core), _notifications(core)
    try:
        _answer(commands, requests, notifications)
    finally:
        core.stop()
        publisher.stop()
        events.close()


def _answer(commands: Connection, requests: dict[str, Any], notifications: dict[str, Any]) -> None:
    """Carry out the service's commands until ``stop`` or the end of the pipe."""
    while True:
        try:
            message = commands.recv()
        except (EOFError, OSError):
            log.warning("the service's process is gone: halting and committing")
            return
        if message[0] == "notify":
            _, name, *args = message
            try:
                notifications[name](*args)
            except Exception:  # a bad notification must not stop the loop's process
                log.exception("notification %r failed", name)
            continue
        _, request_id, name, *args = message
        try:
            value = requests[name](*args)
        except Exception as error:
            answer: tuple = ("error", request_id, type(error).__name__, str(error))
        else:
            if isinstance(value, Future):  # answered when done, from the thread that ends it
                value.add_done_callback(lambda done, rid=request_id: _answer_later(commands, rid, done))
                continue
            answer = ("ok", request_id, value)
        if not _send_answer(commands, answer):
            return
        if name == "stop":
            return


_answer_lock = threading.Lock()  # answers come from the command thread and from futures


def _send_answer(commands: Connection, answer: tuple) -> bool:
    try:
        with _answer_lock:
            commands.send(answer)
    except (OSError, ValueError):
        return False
    return True


def _answer_later(commands: Connection, request_id: int, done: Future) -> None:
    error = done.exception()
    if error is not None:
        _send_answer(commands, ("error", request_id, type(error).__name__, str(error)))
    else:
        _send_answer(commands, ("ok", request_id, done.result()))


def main(argv: list[str]) -> int:
    """``python -m app.runtime.control_process COMMANDS_FD EVENTS_FD``: the service starts
    the child so, and sends its settings first."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _raise_exit)
    commands, events = (Connection(int(fd)) for fd in argv)
    try:
        kind, settings = commands.recv()
    except (EOFError, OSError):
        return 1
    if kind != "settings" or not isinstance(settings, Settings):
        events.send(("failed", "the first message must carry the settings"))
        return 1
    serve(settings, commands, events)
    return 0


if __name__ == "__main__":
    # Run the module under its own name, not as __main__: what it pickles for the service
    # (MemoryFacts) must name a module the service can import.
    from app.runtime import control_process

    raise SystemExit(control_process.main(sys.argv[1:]))
