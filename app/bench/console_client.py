"""A scripted console: one websocket to the service that streams joystick input at 50 Hz and
keeps what the server sends (states, acks with their arrival times, errors, control
notices). The benches drive the service with it, and so do the end-to-end tests
(``tests/support/console_socket.py``)."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable

from websockets.sync.client import ClientConnection, connect

NEUTRAL_AXES = {"x": 0.0, "y": 0.0, "z": 0.0, "yaw": 0.0, "zoom": 0.0}


class ConsoleClient:
    """One websocket connection with a sender thread and a reader thread.

    Parameters:
        url: the service's ``/ws``.
        token: a session token (sent as ``Authorization: Bearer``), or None.
        origin: the ``Origin`` header, or None for none.
        send_rate_hz: how often the input is sent while streaming [Hz] (the console's 50).
        stream: whether to stream input from the start (``streaming`` turns it on and off).
    """

    def __init__(
        self,
        url: str,
        *,
        token: str | None = None,
        origin: str | None = None,
        send_rate_hz: float = 50.0,
        stream: bool = True,
    ) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.ws: ClientConnection = connect(
            url,
            open_timeout=10,
            max_size=2**22,
            additional_headers=headers,
            origin=origin,  # type: ignore[arg-type]  # websockets types it as its Origin str
        )
        self.streaming = stream
        self.period = 1.0 / send_rate_hz  # [s]
        self.states: list[dict] = []
        self.errors: list[dict] = []
        self.controls: list[dict] = []
        self.acks: list[int] = []  # the seq of every ack, in order
        self.ack_times: list[tuple[int, float]] = []  # (seq, perf_counter() at arrival)
        self.sent_at: dict[int, float] = {}  # seq -> perf_counter() at sending
        self.closed: tuple[int, str] | None = None  # (close code, reason) once closed
        self._axes = dict(NEUTRAL_AXES)
        self._deadman = False
        self._seq = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()
        threading.Thread(target=self._stream, daemon=True).start()

    # -- sending ------------------------------------------------------------------------
    def set_input(self, *, deadman: bool | None = None, **axes: float) -> None:
        """What is streamed from now on: the axes given (the others neutral), the deadman."""
        with self._lock:
            if deadman is not None:
                self._deadman = deadman
            self._axes = {**NEUTRAL_AXES, **axes}

    def take_control(self) -> None:
        """Ask for control of the robots."""
        self.ws.send(json.dumps({"type": "take_control"}))

    def send_raw(self, text: str) -> None:
        """Send one message as it is (to test refusals)."""
        self.ws.send(text)

    def send_input_now(self) -> int:
        """Send the current input once, now; returns its seq."""
        with self._lock:
            seq, self._seq = self._seq, self._seq + 1
            message = {"type": "input", "seq": seq, "axes": self._axes, "deadman": self._deadman}
        self.sent_at[seq] = time.perf_counter()
        self.ws.send(json.dumps(message))
        return seq

    def _stream(self) -> None:
        while not self._stop.is_set():
            if self.streaming:
                try:
                    self.send_input_now()
                except Exception:  # closed: the reader records how
                    return
            self._stop.wait(self.period)

    # -- reading ------------------------------------------------------------------------
    def _read(self) -> None:
        kept = {"state": self.states, "error": self.errors, "control": self.controls}
        try:
            for text in self.ws:
                message = json.loads(text)
                kind = message.get("type")
                if kind == "ack":
                    self.acks.append(message["seq"])
                    self.ack_times.append((message["seq"], time.perf_counter()))
                elif kind in kept:
                    kept[kind].append(message)
        except Exception:
            pass  # closed: what arrived is kept
        finally:
            code = self.ws.close_code
            self.closed = (code, self.ws.close_reason or "") if code is not None else (0, "")

    @property
    def state(self) -> dict:
        """The latest state message (waits up to 5 s for a first one)."""
        deadline = time.monotonic() + 5.0
        while not self.states and time.monotonic() < deadline:
            time.sleep(0.01)
        return self.states[-1]

    def wait_for(self, predicate: Callable[[dict], bool], timeout: float = 10.0) -> dict:
        """The first state from now on for which ``predicate`` holds; fails after ``timeout`` [s]."""
        start = len(self.states)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for state in self.states[start:]:
                if predicate(state):
                    return state
            time.sleep(0.01)
        raise AssertionError(f"no state matched within {timeout} s; last: {self.states[-1:]}")

    def wait_error(self, timeout: float = 5.0) -> dict:
        """The next error message; fails after ``timeout`` [s]."""
        start = len(self.errors)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if len(self.errors) > start:
                return self.errors[start]
            time.sleep(0.01)
        raise AssertionError("no error message arrived")

    def close(self) -> None:
        """Stop streaming and close with a close frame."""
        self._stop.set()
        self.ws.close()

    def abort(self) -> None:
        """Drop the TCP connection without a close frame (a pulled cable)."""
        self._stop.set()
        self.streaming = False
        self.ws.socket.close()
