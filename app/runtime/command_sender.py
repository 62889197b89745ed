"""Writes the service's commands to its control process, in order, never blocking the caller."""

from __future__ import annotations

import select
import threading
from collections import deque
from multiprocessing.connection import Connection
from multiprocessing.reduction import ForkingPickler

from app.runtime.control_port import SubmitInput

MAX_WAITING = 500  # commands queued for a child that does not read them (input is shed)
DIRECT_WRITE_BYTES = 4000  # [B] a command this small is written at once (under a page)


class CommandSender:
    """Writes the commands to the child, in order, without ever blocking the caller.

    A command goes straight into the pipe when nothing waits before it and the pipe has
    room for it (the usual case: no thread hop, no added latency); otherwise it is queued
    for the sender thread (:meth:`run`), which may block on a child that does not read.
    A backlog sheds its oldest input, nothing else.
    """

    def __init__(self, commands: Connection) -> None:
        self._commands = commands
        self._items: deque[object] = deque()
        self._ready = threading.Condition()
        self._writing = threading.Lock()  # held while a command is taken and written
        self._poll = select.poll()
        self._poll.register(commands.fileno(), select.POLLOUT)
        self._closed = False

    def deliver(self, item: object) -> None:
        """Send or queue ``item``; never blocks."""
        if not self._items and self._writing.acquire(blocking=False):
            try:
                if not self._items and not self._closed:
                    data = ForkingPickler.dumps(item)
                    # A pipe that polls writable has a free page: one write this small
                    # goes in whole, at once.
                    if len(data) <= DIRECT_WRITE_BYTES and self._poll.poll(0):
                        self._commands.send_bytes(data)
                        return
            except (OSError, ValueError):
                return  # the child is gone: the reader thread reports it
            finally:
                self._writing.release()
        with self._ready:
            if self._closed:
                return
            self._items.append(item)
            if len(self._items) > MAX_WAITING:
                oldest_input = next((i for i in self._items if isinstance(i, SubmitInput)), None)
                if oldest_input is not None:
                    self._items.remove(oldest_input)
            self._ready.notify()

    def run(self) -> None:
        """The sender thread: write what is queued until closed or the pipe breaks."""
        while True:
            with self._ready:
                while not self._items and not self._closed:
                    self._ready.wait()
                if self._closed:
                    return
            with self._writing:  # taken and written under one lock: order is kept
                with self._ready:
                    item = self._items.popleft() if self._items else None
                if item is None:
                    continue
                try:
                    self._commands.send(item)
                except (OSError, ValueError):
                    return

    def close(self) -> None:
        """Stop: nothing more is sent."""
        with self._ready:
            self._closed = True
            self._items.clear()
            self._ready.notify_all()
