"""The memory sync, a thread: commits memories and corrections off the control thread, and keeps
the live memories in step with a database that other cells write too.

It takes :class:`CommitRequest` s (from the loop's correction recorder) and
:class:`ReloadRequest` s from a bounded queue. For each key (operator, tool) it keeps the
stored revision the live network is based on and, once read, that revision's network (the
*base*). A commit replays the request's corrections onto the base with the loop's own
arithmetic (``learn_error``, the same inputs in the same order: the result is the live
network, bit for bit) and writes it as the next revisions, one per correction, by
compare-and-swap on the base's revision, in one transaction with the corrections:

- the stored revision is still the base's: committed; the corrections are numbered
  base + 1, base + 2, …, so that the memory at revision R holds exactly the logged
  corrections up to R;
- another cell committed in between (:class:`MemoryConflictError`): the newer stored
  memory is read, this cell's corrections are replayed onto it and written after it;
  nothing of either side is lost. The live network then moves onto the merged one (see
  :class:`JournaledMemory`), keeping the corrections trained meanwhile.

A request fails only where the database does: the corrections stay pending and are tried
again (every :data:`RETRY_INTERVAL`), and :meth:`MemorySync.committed_revision`, what
the state reports as ``memory.revision``, names only revisions that are in the database.
A reload (an operator takes control, a tool is mounted, an import or a forget) reads the
stored memory and moves the live network onto it the same way. With ``warm_start`` set, a
reload of a key that has never had a memory (none stored, none trained here) first
stores a copy of the tool's population memory as the key's revision 1
(:meth:`~app.store.repository.Repository.warm_start_memory`, which writes nothing if
another cell stored the key first), so that a new operator starts from what the others
taught; its corrections are then committed onto it as onto any stored memory.

Moves onto a newer network are prepared here (read, decode, replay) and swapped in by
``run_between_ticks`` (the loop's :meth:`~app.loop.control_loop.ControlLoop.call`, a dict
assignment between two ticks), so that the control thread never waits for the database.
The decode does share the process's GIL with the loop, so a reload of a large memory
shows in the loop's compute p99 (docs/performance.md, "Memory reloads"); a reload that
finds the revision unchanged reads one integer and decodes nothing.
"""

from __future__ import annotations

import dataclasses
import logging
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from datetime import UTC, datetime
from typing import Any

from app.learning import MRANError
from app.learning.journaled_memory import JournaledMemory
from app.learning.preference_networks import PreferenceNetworks
from app.store.commit_request import CommitRequest
from app.store.repository import CorrectionRecord, MemoryConflictError, MemoryRecord, Repository, StoreError

log = logging.getLogger(__name__)
RETRY_INTERVAL = 1.0  # [s] between two tries of a commit the database refused
CONFLICT_ATTEMPTS = 20  # merges in a row before a commit counts as failed (and is retried)
RELOAD_TIMEOUT = 4.0  # [s] a blocking reload waits this long (the control client's 5 s)

Key = tuple[str, str]


@dataclass
class ReloadRequest:
    """Move the live memory of (operator, tool) onto the stored one; ``done`` gets the
    committed revision (or the error)."""

    operator: str
    tool: str
    done: Future = field(default_factory=Future)


@dataclass
class _KeyState:
    """What the sync knows of one key."""

    revision: int = 0  # the stored revision the live network is based on (0: none)
    base: PreferenceNetworks | None = None  # that revision's networks (None: none), if known
    base_known: bool = False
    included: int = 0  # the live memory's revision up to which the base holds its journal
    live_behind: bool = False  # the live network could not be moved onto the base yet
    reload_failed: bool = False  # the last reload failed: it is tried again
    pending: list[CorrectionRecord] = field(default_factory=list)  # not committed yet
    origin: dict[str, Any] | None = None  # where the base started (shown once it is live)


def _network(record: MemoryRecord | None) -> PreferenceNetworks | None:
    """A stored memory's network (None: nothing stored, forgotten, or unusable: a state that
    cannot be decoded is logged and built on afresh, rather than block the key's commits)."""
    if record is None or not record.state:
        return None
    try:
        return PreferenceNetworks.from_state(record.state)
    except MRANError as error:
        log.error(
            "the stored memory of %r for %r (revision %d) is unusable; its next revision starts afresh: %s",
            record.operator,
            record.tool,
            record.revision,
            error,
        )
        return None


class MemorySync:
    """Commits what the control loop hands over, and reloads, in its own thread."""

    def __init__(
        self,
        repository: Repository,
        memory: JournaledMemory,
        preset: str,
        queue_size: int = 1024,
        *,
        warm_start: bool = False,
    ) -> None:
        self.repository = repository
        self.warm_start = warm_start  # a key never stored starts from the population
        self.memory = memory
        self.preset = preset
        self.requests: queue.Queue[CommitRequest | ReloadRequest] = queue.Queue(maxsize=queue_size)
        self.run_between_ticks: Callable[[Callable[[], Any]], Any] = lambda change: change()
        self._keys: dict[Key, _KeyState] = {}  # the sync thread's alone (after start)
        self._committed: dict[Key, int] = {}
        self._origins: dict[Key, dict[str, Any] | None] = {}  # where each stored memory started
        self._lock = threading.Lock()
        self._overflow: list[ReloadRequest] = []  # reloads that found the queue full
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._retry_at = 0.0  # [s] monotonic
        #: Called in the sync thread after each commit: (operator, tool, the corrections as
        #: logged, the revision committed, that revision's network state). Must not block.
        self.commit_listeners: list[Callable[[str, str, list[CorrectionRecord], int, dict], None]] = []
        self.failures = 0  # commits the database refused (each is tried again)
        self.merges = 0  # commits that merged with another cell's newer revision

    # -- from any thread ----------------------------------------------------------------
    def committed_revision(self, operator: str, tool: str) -> int:
        """The latest revision of (operator, tool) that is in the database."""
        with self._lock:
            return self._committed.get((operator, tool), 0)

    def facts(self, operator: str, tool: str) -> tuple[int, int, int, bool, dict[str, Any] | None]:
        """The live memory's unit count, its revision, the committed revision, whether
        it is full and where it started (None: empty), read together: a reload installs
        a network and reports its revision in one step, so a state never shows one
        without the other."""
        with self._lock:
            return (
                self.memory.n_units(operator, tool),
                self.memory.revision(operator, tool),
                self._committed.get((operator, tool), 0),
                self.memory.is_full(operator, tool),
                self._origins.get((operator, tool)),
            )

    def set_committed(self, operator: str, tool: str, revision: int) -> None:
        """Report ``revision`` as the committed one (a revision committed elsewhere)."""
        with self._lock:
            self._committed[(operator, tool)] = revision

    def loaded(self, operator: str, tool: str, revision: int, origin: dict[str, Any] | None = None) -> None:
        """Before :meth:`start`: the live memory holds the stored ``revision`` of the key
        (loaded at start-up), which started from ``origin``."""
        self._keys[(operator, tool)] = _KeyState(
            revision=revision, included=self.memory.revision(operator, tool), origin=origin
        )
        self._origins[(operator, tool)] = origin
        self.set_committed(operator, tool, revision)

    def request_reload(self, operator: str, tool: str) -> Future:
        """Ask for the key's stored memory to be loaded into the live one; returns at once
        (safe from the control thread) with a future of the committed revision."""
        request = ReloadRequest(operator, tool)
        try:
            self.requests.put_nowait(request)
        except queue.Full:  # the database is down and commits pile up: it waits its turn
            with self._lock:
                self._overflow.append(request)
        return request.done

    def reload(self, operator: str, tool: str, timeout: float = RELOAD_TIMEOUT) -> int:
        """Load the key's stored memory into the live one and wait; returns the committed
        revision (raises what the database or the network raised)."""
        return self.request_reload(operator, tool).result(timeout)

    def start(self) -> None:
        """Start the thread."""
        self._thread = threading.Thread(target=self._run, name="memory-sync", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Commit what is queued (one try each), then stop."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)

    # -- the thread -----------------------------------------------------------------------
    def _run(self) -> None:
        while True:
            stopping = self._stop.is_set()
            commits: dict[Key, list[CorrectionRecord]] = {}
            reloads: list[ReloadRequest] = []
            try:
                first = self.requests.get(timeout=0.05)
            except queue.Empty:
                first = None
            while first is not None:  # take whatever else is waiting
                if isinstance(first, ReloadRequest):
                    reloads.append(first)
                else:
                    commits.setdefault((first.operator, first.tool), []).extend(first.corrections)
                try:
                    first = self.requests.get_nowait()
                except queue.Empty:
                    first = None
            with self._lock:
                reloads += self._overflow
                self._overflow = []
            for key, corrections in commits.items():
                self._state(key).pending.extend(corrections)
            retry = stopping or time.monotonic() >= self._retry_at
            for key, state in self._keys.items():
                if state.pending and (key in commits or retry):
                    self._commit(key)
            if retry and not stopping:  # reloads the database refused: once more
                reloads += [ReloadRequest(*key) for key, state in self._keys.items() if state.reload_failed]
            for request in reloads:
                self._reload(request)
            if stopping and self.requests.empty():
                self._give_up()
                return

    def _state(self, key: Key) -> _KeyState:
        state = self._keys.get(key)
        if state is None:
            state = self._keys[key] = _KeyState()
        return state

    def _commit(self, key: Key) -> None:
        """Commit the key's pending corrections (merging with a newer stored memory)."""
        operator, tool = key
        state = self._keys[key]
        corrections = state.pending
        merged = False
        for _ in range(CONFLICT_ATTEMPTS):
            try:
                if state.base_known:
                    stored, base = state.revision, state.base
                else:
                    record = self.repository.memory(operator, tool)
                    stored, base = (record.revision if record else 0), _network(record)
                    state.origin = record.origin if record is not None else None
                merged = merged or stored != state.revision
                state.base_known = False  # the base changes below: read it again if this fails
                if base is None:
                    base = self.memory.new_network()
                for c in corrections:
                    base.learn_error(
                        c.position, c.zoom_error, azimuth=c.azimuth_error, elevation=c.elevation_error
                    )
                revision = stored + len(corrections)
                logged = [
                    dataclasses.replace(c, memory_revision=stored + i)
                    for i, c in enumerate(corrections, start=1)
                ]
                network = base.to_state()
                self.repository.save_memory(
                    MemoryRecord(
                        operator,
                        tool,
                        revision,
                        base.n_units,
                        base.zoom.params(),
                        network,
                        self.preset,
                        datetime.now(UTC),
                    ),
                    logged,
                    expected_revision=stored,
                )
            except MemoryConflictError:
                continue  # another cell committed since: merge onto its revision
            except StoreError as error:  # the operator or the tool is gone: nothing to keep
                log.error("dropping %d corrections of %s for %s: %s", len(corrections), operator, tool, error)
                state.pending = []
                self.memory.drop_journal(operator, tool, corrections[-1].memory_revision)
                return
            except Exception:  # the database is down or full: keep them, try again
                self._failed(f"could not commit the memory of {operator} for {tool}")
                return
            for listener in self.commit_listeners:
                listener(operator, tool, logged, revision, network)
            state.revision, state.base, state.base_known = revision, base, True
            state.included = corrections[-1].memory_revision  # the live memory's revision
            state.pending = []
            if not merged:  # the live memory holds these corrections already
                self.memory.drop_journal(operator, tool, state.included)
                with self._lock:
                    self._committed[key] = revision
                    self._origins[key] = state.origin
                return
            # Merged: the revision is reported with the merged network's install (or by the
            # reload after it), never before the live memory holds it.
            self.merges += 1
            log.info(
                "merged %d corrections of %s for %s onto another cell's revision %d",
                len(corrections),
                operator,
                tool,
                stored,
            )
            state.live_behind = True
            try:
                self._move_live(key)
            except Exception:  # the loop did not take it in time: again at the next turn
                log.exception("could not move the live memory of %s for %s", operator, tool)
                self.request_reload(operator, tool)
            self.memory.drop_journal(operator, tool, state.included)
            return
        self._failed(
            f"the memory of {operator} for {tool} changed {CONFLICT_ATTEMPTS} times "
            "in a row while committing",
            exc_info=False,
        )

    def _failed(self, message: str, *, exc_info: bool = True) -> None:
        self.failures += 1
        self._retry_at = time.monotonic() + RETRY_INTERVAL
        log.error(message, exc_info=exc_info)

    def _reload(self, request: ReloadRequest) -> None:
        """Move the live memory onto the stored one, if that is newer than its base."""
        key = (request.operator, request.tool)
        state = self._state(key)
        try:
            if state.pending:
                self._commit(key)  # may merge, and move the live memory itself
            if (
                self.warm_start
                and state.revision == 0
                and not state.pending
                and self.memory.revision(*key) == 0
                and self.repository.warm_start_memory(*key) is not None
            ):
                log.info("the memory of %s for %s starts from the population's", *key)
            stored = self.repository.memory_revision(*key)
            if stored != state.revision or (state.live_behind and not state.base_known):
                record = self.repository.memory(*key)
                state.origin = record.origin if record is not None else None
                state.revision = record.revision if record is not None else 0
                state.base, state.base_known = _network(record), True
                state.live_behind = True
            if state.live_behind:
                self._move_live(key)  # and reports the revision committed with it
            else:
                with self._lock:
                    self._committed[key] = state.revision
                    self._origins[key] = state.origin
        except Exception as error:
            log.warning(
                "could not load the memory of %s for %s (tried again in %.0f s): %s",
                *key,
                RETRY_INTERVAL,
                error,
            )
            state.reload_failed = True
            self._retry_at = time.monotonic() + RETRY_INTERVAL
            request.done.set_exception(error)
            return
        state.reload_failed = False
        request.done.set_result(state.revision)

    def _move_live(self, key: Key) -> None:
        """Make the live network the base plus the live corrections it does not hold."""
        state = self._keys[key]
        net = state.base.copy() if state.base is not None else None
        through = state.included
        for entry in self.memory.journal_after(*key, state.included):
            net = net or self.memory.new_network()
            entry.replay(net)
            through = entry.revision

        def install() -> None:  # the network and its revision at once (see :meth:`facts`)
            with self._lock:
                self.memory.install(*key, net, through)
                self._committed[key] = state.revision
                self._origins[key] = state.origin

        self.run_between_ticks(install)
        state.live_behind = False

    def _give_up(self) -> None:
        """At stop: say what could not be committed (it was never reported committed)."""
        for (operator, tool), state in self._keys.items():
            if state.pending:
                log.error(
                    "stopping with %d corrections of %s for %s not committed",
                    len(state.pending),
                    operator,
                    tool,
                )
        with self._lock:
            left, self._overflow = self._overflow, []
        for request in left:
            request.done.set_exception(RuntimeError("the memory sync stopped"))
