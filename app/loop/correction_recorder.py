"""Collects the operator's corrections in the control thread and hands finished ones on.

A correction episode is a run of policy ticks that trained (the zoom, the viewpoint, or
both: one record per policy tick, with the viewpoint's errors where it was trained).
It is finished when the zoom
axis is back in its dead band (a policy tick that did not train), when the robots halt,
or when the key (operator, tool) changes; a long episode is also handed on every
``flush_interval`` so that nothing waits longer than that to be committed. Handing on is
a non-blocking put into the memory sync's bounded queue; if the queue is full the records
stay here for the next try, so the control loop never waits on the database.
"""

from __future__ import annotations

import queue
from datetime import UTC, datetime

from app.loop.learning_camera import TickReport
from app.store.commit_request import CommitRequest
from app.store.memory_sync import ReloadRequest
from app.store.repository import CorrectionRecord


class CorrectionRecorder:
    """Turns tick reports into :class:`CommitRequest` s for the memory sync."""

    def __init__(
        self, requests: queue.Queue[CommitRequest | ReloadRequest], flush_interval: float = 0.25
    ) -> None:
        self.requests = requests
        self.flush_interval = flush_interval  # [s]
        self._pending: CommitRequest | None = None
        self._opened_at = 0.0

    def record(
        self,
        report: TickReport,
        operator: str,
        tool: str,
        joystick_zoom: float,
        revision: int,
        now: float,
        halted: bool,
    ) -> None:
        """Take one tick's report (``now`` [s] monotonic, ``revision`` after training)."""
        pending = self._pending
        if pending is not None and (pending.operator, pending.tool) != (operator, tool):
            self.flush()
            pending = None
        view_trained = getattr(report, "view_trained", (False, False))  # a zoom-only report
        if report.trained or any(view_trained):
            if pending is None:
                pending = self._pending = CommitRequest(operator, tool)
                self._opened_at = now
            x, y, z = (float(v) for v in report.position)
            view_error = getattr(report, "view_error", (0.0, 0.0))
            azimuth, elevation = (e if t else None for e, t in zip(view_error, view_trained, strict=True))
            pending.corrections.append(
                CorrectionRecord(
                    datetime.now(UTC),
                    operator,
                    tool,
                    (x, y, z),
                    joystick_zoom,
                    report.error if report.trained else 0.0,
                    revision,
                    azimuth,
                    elevation,
                )
            )
            if now - self._opened_at >= self.flush_interval:
                self.flush()
        elif pending is not None and (report.policy_tick or halted):
            self.flush()

    def flush(self) -> None:
        """Hand the pending episode to the memory sync now, if the queue has room."""
        if self._pending is None:
            return
        try:
            self.requests.put_nowait(self._pending)
        except queue.Full:
            return  # kept; tried again at the next tick
        self._pending = None
