"""The link to one control process: its two pipes, the thread that writes the commands and
the thread that reads what comes back.

No caller ever waits on a pipe: a command goes through :class:`CommandSender` (written at
once when there is room, else queued for its thread), and a question waits on a Future that
the reader thread completes, with a timeout. What the child sends is handed to the
supervisor (:class:`~app.runtime.process_control.ProcessControl`) through three callbacks:
a state, an acknowledged input, and the end of the pipe, after which every question still
waiting fails with the reason the supervisor gives.
"""

from __future__ import annotations

import itertools
import logging
import threading
from collections.abc import Callable
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from multiprocessing.connection import Connection

from app.runtime.command_sender import CommandSender
from app.runtime.control_envelopes import Answered, Asked, InputApplied, Refused
from app.runtime.control_port import CoreError, CoreState, Question

log = logging.getLogger(__name__)


class ChildLink:
    """The pipes to one started child, and the two threads that serve them."""

    def __init__(
        self,
        commands: Connection,
        events: Connection,
        on_state: Callable[[CoreState], None],
        on_input_applied: Callable[[int, int], None],
        on_gone: Callable[[], str],
    ) -> None:
        """``on_gone`` is called once, from the reader thread, when the child's end of the
        pipe closes; it returns the reason that the questions still waiting fail with."""
        self._commands = commands
        self._events = events
        self._on_state = on_state
        self._on_input_applied = on_input_applied
        self._on_gone = on_gone
        self._sender = CommandSender(commands)
        self._pending: dict[int, Future] = {}
        self._pending_lock = threading.Lock()
        self._ended = False  # the reader has ended (under _pending_lock)
        #: the pipe carried something that could not be read: the child may still run
        self.broken = False
        self._ids = itertools.count(1)
        self._threads = [
            threading.Thread(target=self._sender.run, name="control-commands", daemon=True),
            threading.Thread(target=self._read, name="control-events", daemon=True),
        ]

    def start(self) -> None:
        """Start the sender and the reader threads."""
        for thread in self._threads:
            thread.start()

    def deliver(self, command: object) -> None:
        """Send a notice (or any envelope); never blocks, dropped once the link is closed."""
        self._sender.deliver(command)

    def ask(self, question: Question, timeout: float) -> tuple[object, int]:
        """Send ``question`` and wait at most ``timeout`` [s] for its answer: the value and
        the tick after which states show it. Raises the child's :class:`CoreError`, or an
        ``unavailable`` one on the timeout or the child's end."""
        answer: Future = Future()
        asked = Asked(next(self._ids), question)
        with self._pending_lock:
            if self._ended:  # the reader has failed every question already: no one would answer
                raise CoreError("unavailable", "the control process is not running")
            self._pending[asked.id] = answer
        self._sender.deliver(asked)
        try:
            return answer.result(timeout)
        except FutureTimeout:
            raise CoreError(
                "unavailable",
                f"the control process did not answer {type(question).__name__} within {timeout:g} s",
            ) from None
        finally:
            with self._pending_lock:
                self._pending.pop(asked.id, None)

    def events_waiting(self) -> bool:
        """Whether the child has sent something the reader has not read yet (a readiness
        check only; False once the pipe is closed)."""
        try:
            return self._events.poll(0)
        except (OSError, ValueError, EOFError):
            return False

    def close(self) -> None:
        """Stop sending, wait briefly for both threads, and close the pipes."""
        self._sender.close()
        for thread in self._threads:
            if thread.is_alive():
                thread.join(2.0)
        self._commands.close()
        self._events.close()

    def _read(self) -> None:
        """The reader thread: hand over what the child sends until its end of the pipe.

        A message that cannot be handed over is logged and the next one read; a pipe that
        cannot be read any more (its end, or a message that does not unpickle) ends the
        link, and the supervisor hears of it whatever the cause."""
        try:
            while True:
                try:
                    message = self._events.recv()
                except (EOFError, OSError):
                    break
                except Exception:  # an undecodable message: the link is broken
                    self.broken = True
                    log.exception("the control process sent what cannot be read; the link ends")
                    break
                try:
                    self._hand_over(message)
                except Exception:  # one message's fault must not end the states
                    log.exception("a message of the control process failed")
        finally:
            self._end()

    def _hand_over(self, message: object) -> None:
        if isinstance(message, InputApplied):
            self._on_input_applied(message.seq, message.tick)
        elif isinstance(message, CoreState):
            self._on_state(message)
        elif isinstance(message, Answered | Refused):
            with self._pending_lock:
                answer = self._pending.pop(message.id, None)
            if answer is not None:
                if isinstance(message, Answered):
                    answer.set_result((message.value, message.tick))
                else:
                    answer.set_exception(message.error)

    def _end(self) -> None:
        reason = self._on_gone()
        self._sender.close()
        with self._pending_lock:
            self._ended = True
            pending, self._pending = self._pending, {}
        for answer in pending.values():
            answer.set_exception(CoreError("unavailable", reason))
