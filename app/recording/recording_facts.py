"""What the state says of the recording in progress (the control boundary carries it)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RecordingFacts:
    """What the state says of the recording."""

    file: str | None  # the id of the recording in progress (None: not recording)
    bytes: int  # of that file so far
    dropped: int  # samples dropped because the writer fell behind, since the service started
    error: str | None = None  # why recording stopped, if it did
