"""The messages between an :class:`~app.drivers.rsi_process.RsiDriverProcess` and its child.

Notices (:class:`CommandPositions`, :class:`Hold`) get no answer; each :class:`Question`
is answered by one value of the type it names; the child opens with :class:`Started` or
:class:`StartFailed`. Values are plain data (tuples, floats, dicts), so they pickle cheaply.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, Literal, TypeVar

import numpy as np

T = TypeVar("T")


@dataclass(frozen=True)
class Started:
    """The child's driver is answering on ``address``."""

    address: tuple[str, int]


@dataclass(frozen=True)
class StartFailed:
    """The child could not start: the CPUs it was given, or the driver itself."""

    kind: Literal["affinity", "driver"]
    reason: str


@dataclass(frozen=True)
class CommandPositions:
    """The loop's command: joint positions [rad]/[m] and velocities [rad/s]/[m/s] (or None)."""

    q: tuple[float, ...]
    velocity: tuple[float, ...] | None


@dataclass(frozen=True)
class Hold:
    """Ramp to standstill and stay there."""


class Question(Generic[T]):
    """A request the child answers with one value of type ``T``."""


@dataclass(frozen=True)
class ReadStatus(Question[dict]):
    """The driver's link status (plus the child's process id and CPUs)."""


@dataclass(frozen=True)
class ReadFault(Question[str | None]):
    """The driver's fault, or None."""


@dataclass(frozen=True)
class ClearFault(Question[bool]):
    """Clear the driver's fault; whether it could."""


@dataclass(frozen=True)
class ReadCorrection(Question[tuple[np.ndarray, np.ndarray]]):
    """The last correction sent and the session's start pose [deg]/[mm]."""


@dataclass(frozen=True)
class Close(Question[bool]):
    """Stop cleanly within ``timeout_s`` [s] and exit; whether the robot was told to stop."""

    timeout_s: float
