"""Scene tickets: how a 3D view on another site proves whose session it belongs to.

The console loads the 3D views from another site (``localhost`` for a console on
``127.0.0.1`` and back) so that Chromium renders them in a process of their own (their
software WebGL then cannot stall the page's input loop). The session cookie is the
console's site's and SameSite=Strict: it does not go there. So the console asks for a
ticket (``POST /scene/tickets``, with its cookie) and puts it in the frames' path
(``/scene/t/<ticket>/``). A ticket is random
(256 bits), bound to the session that asked for it, and worth only as long as that
session is (the relay checks the session in the database at every use and every
0.5 s while a websocket is open). It grants the scene only, never the API.
"""

from __future__ import annotations

import secrets
import threading
import time

MAX_TICKETS = 1024  # tickets kept; the oldest go first beyond this
TICKET_LIFETIME_S = 24 * 3600.0  # [s] an upper bound; the session's own expiry comes first


class SceneTickets:
    """Tickets and the session token each stands for; thread-safe."""

    def __init__(self, capacity: int = MAX_TICKETS, lifetime_s: float = TICKET_LIFETIME_S) -> None:
        self.capacity = capacity
        self.lifetime_s = lifetime_s  # [s]
        self._lock = threading.Lock()
        self._tickets: dict[str, tuple[str, float]] = {}  # ticket -> (session token, expiry)

    def issue(self, session_token: str) -> str:
        """A new ticket for ``session_token``."""
        ticket = secrets.token_urlsafe(32)
        with self._lock:
            while len(self._tickets) >= self.capacity:
                self._tickets.pop(next(iter(self._tickets)))
            self._tickets[ticket] = (session_token, time.monotonic() + self.lifetime_s)
        return ticket

    def session_token(self, ticket: str) -> str | None:
        """The session token ``ticket`` stands for, or None (unknown or expired)."""
        with self._lock:
            found = self._tickets.get(ticket)
            if found is not None and found[1] < time.monotonic():
                del self._tickets[ticket]
                found = None
        return None if found is None else found[0]

    def revoke(self, ticket: str) -> None:
        """Forget a ticket (its session ended)."""
        with self._lock:
            self._tickets.pop(ticket, None)
