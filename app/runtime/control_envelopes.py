"""The envelopes of the pipe between the service and its control process.

The commands themselves are the boundary's typed notices and questions
(:mod:`app.runtime.control_port`); this module holds what carries them and what comes
back, so that both ends (:mod:`app.runtime.control_child` and
:mod:`app.runtime.child_link`) import one definition:

- service to child: a notice as it is, or a question wrapped in :class:`Asked`;
- child to service: :class:`Ready` or :class:`Failed` once, then :class:`InputApplied`,
  :class:`~app.runtime.control_port.CoreState`, and :class:`Answered` or :class:`Refused`
  for each question.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.runtime.control_port import CoreError, CoreState, Question


@dataclass(frozen=True)
class Asked:
    """A question of the service, with the id its answer carries."""

    id: int
    question: Question


@dataclass(frozen=True)
class Ready:
    """The core is built and its loop runs: its first state."""

    state: CoreState


@dataclass(frozen=True)
class Failed:
    """The core could not be built (the service reports it and does not start)."""

    message: str


@dataclass(frozen=True)
class InputApplied:
    """A tick has applied input ``seq``."""

    seq: int
    tick: int


@dataclass(frozen=True)
class Answered:
    """The answer to question ``id``; states of ticks after ``tick`` show its effect."""

    id: int
    value: object
    tick: int


@dataclass(frozen=True)
class Refused:
    """Question ``id`` failed."""

    id: int
    error: CoreError
