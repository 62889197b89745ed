"""The scene relay's open websockets: at most a few per account, each watched for its session.

A console page opens two scene websockets (the cell view and the camera view), so an
account may hold ``SCENE_SOCKETS_PER_CONSOLE`` times ``LCP_MAX_SOCKETS_PER_OPERATOR`` of
them; one more is closed with 4429, as for ``/ws``. Every open one is re-checked by the
app's one session watch (:mod:`app.api.session_watch`), which sets its ``ended``.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

SCENE_SOCKETS_PER_CONSOLE = 2  # the cell view and the camera view


@dataclass(eq=False)
class SceneSocket:
    """One relayed scene websocket of a session."""

    operator: str
    session: str  # SHA-256 of the session token ("" for an app without sessions)
    ended: asyncio.Event = field(default_factory=asyncio.Event)


class SceneSockets:
    """The open scene websockets, by account."""

    def __init__(self, per_operator: int) -> None:
        self.per_operator = per_operator  # most open at once per account
        self._open: list[SceneSocket] = []

    def open(self, operator: str, session: str) -> SceneSocket | None:
        """Register a new socket of ``operator``; None if the account holds its cap."""
        if sum(1 for s in self._open if s.operator == operator) >= self.per_operator:
            return None
        socket = SceneSocket(operator, session)
        self._open.append(socket)
        return socket

    def close(self, socket: SceneSocket) -> None:
        """Forget a socket that closed."""
        if socket in self._open:
            self._open.remove(socket)

    @property
    def watched(self) -> tuple[SceneSocket, ...]:
        """The open sockets whose sessions need watching (those of a session)."""
        return tuple(s for s in self._open if s.session)
