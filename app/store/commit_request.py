"""What the memory sync is asked to commit: one memory's new corrections."""

from __future__ import annotations

from dataclasses import dataclass, field

from app.store.repository import CorrectionRecord


@dataclass
class CommitRequest:
    """Commit the memory of (operator, tool) with these new corrections."""

    operator: str
    tool: str
    corrections: list[CorrectionRecord] = field(default_factory=list)
