"""A scripted operator for ``bench service``: streams joystick input over the websocket at
50 Hz, keeps the states and when each input's ack arrived (the round trip)."""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable

from websockets.sync.client import ClientConnection, connect

NEUTRAL_AXES = {"x": 0.0, "y": 0.0, "z": 0.0, "yaw": 0.0, "zoom": 0.0}


class ConsoleClient:
    """One websocket connection with a sender thread and a reader thread."""

    def __init__(
        self,
        url: str,
        *,
        token: str | None = None,
        send_rate_hz: float = 50.0,
        stream: bool = True,
    ) -> None:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        self.ws: ClientConnection = connect(url, open_timeout=10, max_size=2**22, additional_headers=headers)
        self.axes = dict(NEUTRAL_AXES)
        self.deadman = False
        self.seq = 0
        self.streaming = stream
        self.period = 1.0 / send_rate_hz
        self.states: list[dict] = []
        self.acks: list[tuple[int, float]] = []  # (seq, received at)
        self.sent_at: dict[int, float] = {}
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self._sender = threading.Thread(target=self._send_loop, daemon=True)
        self._sender.start()

    # -- sending ------------------------------------------------------------------------
    def set_input(self, *, deadman: bool | None = None, **axes: float) -> None:
        """Change what the sender streams from now on."""
        with self._lock:
            if deadman is not None:
                self.deadman = deadman
            self.axes = {**NEUTRAL_AXES, **axes}

    def send_input_now(self) -> int:
        """Send the current input once, now; returns its seq."""
        with self._lock:
            seq = self.seq
            self.seq += 1
            message = {"type": "input", "seq": seq, "axes": self.axes, "deadman": self.deadman}
        self.sent_at[seq] = time.perf_counter()
        self.ws.send(json.dumps(message))
        return seq

    def _send_loop(self) -> None:
        while not self._stop.is_set():
            if self.streaming:
                try:
                    self.send_input_now()
                except Exception:
                    return
            time.sleep(self.period)

    # -- reading ------------------------------------------------------------------------
    def _read(self) -> None:
        try:
            for text in self.ws:
                message = json.loads(text)
                kind = message.get("type")
                if kind == "state":
                    self.states.append(message)
                elif kind == "ack":
                    self.acks.append((message["seq"], time.perf_counter()))
        except Exception:
            pass  # closed: the bench reads what arrived

    @property
    def state(self) -> dict:
        """The latest state message."""
        deadline = time.monotonic() + 5.0
        while not self.states and time.monotonic() < deadline:
            time.sleep(0.01)
        return self.states[-1]

    def wait_for(self, predicate: Callable[[dict], bool], timeout: float = 10.0) -> dict:
        """The first new state for which ``predicate`` holds; fails after ``timeout`` [s]."""
        start = len(self.states)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for state in self.states[start:]:
                if predicate(state):
                    return state
            time.sleep(0.01)
        raise AssertionError(f"no state matched within {timeout} s; last: {self.states[-1:]}")

    def close(self) -> None:
        """Stop streaming and close with a close frame."""
        self._stop.set()
        self.ws.close()
