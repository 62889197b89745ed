"""The life cycle shared by the benches' link emulators (the TCP proxy, the UDP relay): an
event loop in a thread of their own, so that synchronous code, or code on another loop,
can use them, started until it listens and stopped from any thread (or as a context
manager)."""

from __future__ import annotations

import asyncio
import contextlib
import threading
from types import TracebackType
from typing import Self

STOP_TIMEOUT_S = 10.0  # longest wait for an emulator's thread to end


class EmulatorThread:
    """An emulator on ``127.0.0.1:{port}`` served by :meth:`_run` in a thread of its own.

    :meth:`_run` runs the emulator's event loop, setting ``_loop`` and ``_stopping`` on it,
    then :meth:`_listening_on` once it listens (or :meth:`_listen_failed`), and returns
    once ``_stopping`` is set.
    """

    thread_name = "link-emulator"
    what = "the emulator"  # for the errors: "the proxy", "the relay"

    def __init__(self) -> None:
        self._port: int | None = None
        self._thread: threading.Thread | None = None
        self._listening = threading.Event()
        self._failure: BaseException | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stopping: asyncio.Event | None = None

    @property
    def port(self) -> int:
        """The port on 127.0.0.1 that the emulator listens on (once started)."""
        if self._port is None:
            raise RuntimeError(f"{self.what} is not started")
        return self._port

    def start(self) -> None:
        """Start the thread; returns once the emulator listens (raises if it cannot)."""
        if self._thread is not None:
            raise RuntimeError(f"{self.what} was started already")
        self._thread = threading.Thread(target=self._run, name=self.thread_name, daemon=True)
        self._thread.start()
        self._listening.wait()
        if self._failure is not None:
            self._thread.join(STOP_TIMEOUT_S)
            raise self._failure

    def stop(self) -> None:
        """Close every socket and connection of the emulator, and end its thread."""
        if self._thread is None:
            return
        if self._loop is not None and self._stopping is not None:
            with contextlib.suppress(RuntimeError):  # the loop has ended already
                self._loop.call_soon_threadsafe(self._stopping.set)
        self._thread.join(STOP_TIMEOUT_S)

    def __enter__(self) -> Self:
        """Start the emulator (see :meth:`start`)."""
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Stop the emulator (see :meth:`stop`)."""
        self.stop()

    def _run(self) -> None:
        raise NotImplementedError

    def _begin(self) -> asyncio.Event:
        """On the emulator's loop, first: the event that stops it."""
        self._loop = asyncio.get_running_loop()
        self._stopping = asyncio.Event()
        return self._stopping

    def _listening_on(self, port: int) -> None:
        self._port = port
        self._listening.set()

    def _listen_failed(self, error: BaseException) -> None:
        self._failure = error
        self._listening.set()
