"""The writer thread: commits memories and corrections off the control thread.

It takes :class:`CommitRequest` s from a bounded queue, copies the named memory (its
state at its current revision) from the :class:`PreferenceMemory`, and stores it with the
new corrections in one transaction. Only then does the memory count as committed:
:meth:`MemoryWriter.committed_revision` is what the state reports as ``memory.revision``.
"""

from __future__ import annotations

import logging
import queue
import threading
from datetime import UTC, datetime

from app.learning import PreferenceMemory
from app.loop.correction_recorder import CommitRequest
from app.store.repository import MemoryRecord, Repository

log = logging.getLogger(__name__)


class MemoryWriter:
    """Commits what the control loop hands over, in its own thread."""

    def __init__(self, repository: Repository, memory: PreferenceMemory, preset: str,
                 queue_size: int = 1024) -> None:
        self.repository = repository
        self.memory = memory
        self.preset = preset
        self.requests: queue.Queue[CommitRequest] = queue.Queue(maxsize=queue_size)
        self._committed: dict[tuple[str, str], int] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.failures = 0

    def committed_revision(self, operator: str, tool: str) -> int:
        """The latest revision of (operator, tool) that is in the database."""
        with self._lock:
            return self._committed.get((operator, tool), 0)

    def set_committed(self, operator: str, tool: str, revision: int) -> None:
        """Record a revision committed elsewhere (loaded at start, imported, forgotten)."""
        with self._lock:
            self._committed[(operator, tool)] = revision

    def start(self) -> None:
        """Start the thread."""
        self._thread = threading.Thread(target=self._run, name="memory-writer", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Commit what is queued, then stop."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10.0)

    def _run(self) -> None:
        while not (self._stop.is_set() and self.requests.empty()):
            try:
                first = self.requests.get(timeout=0.05)
            except queue.Empty:
                continue
            batch = {(first.operator, first.tool): list(first.corrections)}
            while True:  # merge whatever else is waiting: one snapshot per key
                try:
                    more = self.requests.get_nowait()
                except queue.Empty:
                    break
                batch.setdefault((more.operator, more.tool), []).extend(more.corrections)
            for (operator, tool), corrections in batch.items():
                self._commit(operator, tool, corrections)

    def _commit(self, operator: str, tool: str, corrections: list) -> None:
        snapshot = self.memory.snapshot(operator, tool)
        revision = snapshot["revision"]
        state = snapshot["state"]
        record = MemoryRecord(
            operator, tool, revision, self.memory.n_units(operator, tool),
            state.get("params", {}), state, self.preset, datetime.now(UTC),
        )
        try:
            self.repository.save_memory(record, corrections)
        except Exception:  # the database is down or full: keep running, say so
            self.failures += 1
            log.exception("could not commit the memory of %s for %s", operator, tool)
            return
        with self._lock:
            if revision > self._committed.get((operator, tool), 0):
                self._committed[(operator, tool)] = revision
