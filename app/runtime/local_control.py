"""The control port with the core in this process (``LCP_CONTROL_PROCESS=false``).

The same boundary as :class:`app.runtime.process_control.ProcessControl`, carried out by
direct calls: tests use it to reach the core's parts (:attr:`LocalControl.core`), and the
service bench compares the two. The loop runs in a thread of the web server's process and
shares its GIL, so it keeps time worse (docs/performance.md); it cannot hang apart from
the web server, so there is nothing to watch or kill.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable
from typing import TypeVar, cast

from app.runtime.control_core import ControlCore, resolved
from app.runtime.control_port import (
    Asks,
    CoreError,
    CoreState,
    LatchEStop,
    Notice,
    Question,
    ResetEStop,
    SetControllerConnected,
)

T = TypeVar("T")


class LocalControl:
    """A :class:`app.runtime.control_core.ControlCore` in this process, behind the
    boundary of :class:`app.runtime.control_port.ControlPort`."""

    def __init__(self, core: ControlCore) -> None:
        self.core = core
        self._connected = False

    @property
    def operator(self) -> str:
        """Whose memories the loop serves."""
        return self.core.loop.operator

    @property
    def tool(self) -> str:
        """The mounted tool."""
        return self.core.loop.tool

    @property
    def connected(self) -> bool:
        """Whether a controlling connection is present."""
        return self._connected

    @property
    def running(self) -> bool:
        """Whether the loop's thread runs."""
        return self.core.loop.running

    @property
    def pid(self) -> int | None:
        """This process's id: the core runs here."""
        return os.getpid()

    def start(self) -> None:
        """Start the memory sync, the link monitor and the loop."""
        self.core.start()

    def stop(self) -> None:
        """Halt, stop the loop, commit what is pending."""
        self.core.stop()

    def state(self) -> CoreState | None:
        """The loop's newest snapshot and its memory's facts."""
        snapshot = self.core.loop.snapshot
        if snapshot is None:
            return None
        return CoreState(
            snapshot, self.core.memory_facts(snapshot.operator, snapshot.tool), self.core.recording_facts()
        )

    def send(self, notice: Notice) -> None:
        """Carry out a notice (a failure is logged by the core, never raised)."""
        if isinstance(notice, SetControllerConnected):
            self._connected = notice.connected
        with contextlib.suppress(CoreError):
            self.core.apply(notice)

    def ask(self, question: Asks[T], timeout: float = 2.0) -> T:
        """The core's answer (a reload waits for the database at most ``timeout``)."""
        return cast(T, resolved(self.core.apply(cast(Question, question)), timeout))

    def estop(self, reason: str, by: str | None = None) -> None:
        """Latch an e-stop (the next tick halts)."""
        self.send(LatchEStop(reason, by))

    def reset_estop(self, by: str | None = None) -> bool:
        """Release the e-stop; never restarts anything (returns False)."""
        self.ask(ResetEStop(by))
        return False

    def add_ack_listener(self, listener: Callable[[int, int], None]) -> None:
        """Call ``listener(seq, tick)`` from the loop thread when input ``seq`` is applied."""
        self.core.loop.add_ack_listener(listener)

    def remove_ack_listener(self, listener: Callable[[int, int], None]) -> None:
        """Stop calling ``listener``."""
        self.core.loop.remove_ack_listener(listener)
