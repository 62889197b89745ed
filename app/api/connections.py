"""Who is connected: one controlling connection at a time, any number of observers.

The first connection controls when nobody does; the others observe. Control moves only
openly: a connection takes it (the previous holder is told who took it) or releases it.
When the controller leaves, nobody controls until a connection takes control.

Each connection remembers the digest of the session token it opened with, so that a
logout through this service can end that session's connections at once
(:meth:`ConnectionHub.end_session`); sessions ended elsewhere (another service on the same
database, an expiry, a removed operator) are found by the connection's own periodic check
(``app/api/websocket.py``).
"""

from __future__ import annotations

import asyncio
from collections import deque
from dataclasses import dataclass, field
from itertools import count

_ids = count(1)
OUTBOX_MESSAGES = 512  # acks and notices kept for a writer that lags; the oldest go first


@dataclass(eq=False)
class Connection:
    """One websocket client of a logged-in operator."""

    operator: str
    role: str
    session: str = ""  # SHA-256 of the session token the connection opened with
    ended: asyncio.Event = field(default_factory=asyncio.Event)  # its session is over
    outbox: deque[str] = field(default_factory=lambda: deque(maxlen=OUTBOX_MESSAGES))
    state_text: str | None = None  # the newest encoded state not yet sent (older ones are dropped)
    wake: asyncio.Event = field(default_factory=asyncio.Event)  # something to send
    id: int = field(default_factory=lambda: next(_ids))
    controller: bool = False
    last_notice: float = float("-inf")  # [s] monotonic, last "you observe" notice
    last_seq: int = -1  # seq of the last input on the websocket (older or repeated is refused)
    applied_seq: int = -1  # seq of the newest input applied, by either path
    input_peer: str | None = None  # the WebRTC peer whose input channel it also uses
    inputs_applied: int = 0  # inputs handed to the loop (each seq once, by either path)
    channel_inputs: int = 0  # inputs that arrived on the data channel (first or not)

    def send_later(self, text: str) -> None:
        """Queue a message for this connection's writer (drops the oldest if full)."""
        self.outbox.append(text)
        self.wake.set()

    def offer_state(self, text: str) -> None:
        """Hand the writer the newest state; one it has not sent yet is replaced, so a
        client that reads slowly gets the latest state, never a growing backlog."""
        self.state_text = text
        self.wake.set()


class ConnectionHub:
    """The connections and which one controls."""

    def __init__(self) -> None:
        self._connections: list[Connection] = []
        self.controller: Connection | None = None

    @property
    def connections(self) -> tuple[Connection, ...]:
        """The open connections."""
        return tuple(self._connections)

    def count_of(self, operator: str) -> int:
        """How many connections ``operator`` has open."""
        return sum(1 for c in self._connections if c.operator == operator)

    def join(self, operator: str, role: str, session: str = "") -> Connection:
        """Register a connection of the session with token digest ``session``; it
        controls if nobody does."""
        connection = Connection(operator, role, session)
        self._connections.append(connection)
        if self.controller is None:
            self._give_control(connection)
        return connection

    def leave(self, connection: Connection) -> bool:
        """Forget a connection; returns whether it was the controller."""
        if connection in self._connections:
            self._connections.remove(connection)
        return self.release(connection)

    def take(self, connection: Connection) -> Connection | None:
        """Give control to ``connection``; returns the previous holder (if another)."""
        previous = self.controller
        if previous is connection:
            return None
        self._give_control(connection)
        return previous

    def release(self, connection: Connection) -> bool:
        """``connection`` gives up control; returns whether it had it."""
        if self.controller is not connection:
            return False
        connection.controller = False
        self.controller = None
        return True

    def end_session(self, session: str) -> int:
        """Mark every connection of the session with token digest ``session`` as ended
        (each closes itself, halting first if it controls); returns how many."""
        ended = [c for c in self._connections if c.session == session]
        for connection in ended:
            connection.ended.set()
        return len(ended)

    def _give_control(self, connection: Connection) -> None:
        if self.controller is not None:
            self.controller.controller = False
        connection.controller = True
        self.controller = connection

    @property
    def controller_name(self) -> str | None:
        """The operator in control."""
        return self.controller.operator if self.controller else None

    @property
    def observers(self) -> int:
        """Connections that do not control."""
        return sum(1 for c in self._connections if not c.controller)
