"""Who is connected: one controlling connection at a time, any number of observers."""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import count

_ids = count(1)


@dataclass(eq=False)
class Connection:
    """One websocket client."""

    operator: str
    id: int = field(default_factory=lambda: next(_ids))
    controller: bool = False
    last_notice: float = float("-inf")  # [s] monotonic, last "you observe" notice


class ConnectionHub:
    """Hands control to the first connection; the others observe until it leaves."""

    def __init__(self) -> None:
        self._connections: list[Connection] = []
        self.controller: Connection | None = None

    def join(self, operator: str) -> Connection:
        """Register a connection; it controls if nobody does."""
        connection = Connection(operator)
        self._connections.append(connection)
        if self.controller is None:
            self._give_control(connection)
        return connection

    def leave(self, connection: Connection) -> bool:
        """Forget a connection; returns whether it was the controller."""
        if connection in self._connections:
            self._connections.remove(connection)
        if self.controller is connection:
            connection.controller = False
            self.controller = None
            return True
        return False

    def _give_control(self, connection: Connection) -> None:
        if self.controller is not None:
            self.controller.controller = False
        connection.controller = True
        self.controller = connection

    @property
    def observers(self) -> int:
        """Connections that do not control."""
        return sum(1 for c in self._connections if not c.controller)
