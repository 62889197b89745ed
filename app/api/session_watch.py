"""The re-check of every open websocket's session, in one query per interval.

A session can end elsewhere: a logout on another service that shares the database, an
expiry, the removal of the operator. One task of the app looks up the sessions of all open
websockets (the console's ``/ws`` and the scene relay's) every ``SESSION_CHECK_INTERVAL``
seconds in a single indexed query, run off the event loop, and marks each one whose session
no longer holds (or now belongs to someone else) as ended; a console connection then halts
the robots if it controls them, and each closes with 1008 (``app/api/websocket.py``,
``app/api/scene_relay.py``). A logout through this service ends its
connections at once (:meth:`ConnectionHub.end_session`), without waiting for this check.

Before, every connection ran its own lookup four times a second: 200 observers made 800
queries a second through the event loop's small thread pool, and every REST request,
the e-stop's included, queued behind them.

A database that cannot be asked cannot vouch for any session: after
``SESSION_CHECK_FAILURES`` failed checks in a row every connection counts as ended.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable, Iterable
from typing import Protocol

from app.service import Service

log = logging.getLogger(__name__)
SESSION_CHECK_INTERVAL = 0.25  # [s] between two checks of the open connections' sessions
SESSION_CHECK_FAILURES = 5  # database errors in a row after which the sessions count as ended


class WatchedSocket(Protocol):
    """An open websocket of a session: whose, and the event that ends it."""

    operator: str
    session: str  # SHA-256 of the session token it opened with
    ended: asyncio.Event


async def watch_sessions(service: Service, sockets: Callable[[], Iterable[WatchedSocket]]) -> None:
    """Check the sessions of the open ``sockets()`` every interval until cancelled."""
    failures = 0
    while True:
        await asyncio.sleep(SESSION_CHECK_INTERVAL)
        connections = [c for c in sockets() if not c.ended.is_set()]
        if not connections:
            continue
        digests = {c.session for c in connections}
        try:
            live = await asyncio.to_thread(service.repository.live_sessions, digests)
        except Exception:  # the database is unreachable
            failures += 1
            log.warning(
                "could not check the console connections' sessions (%d in a row)",
                failures,
                exc_info=failures == 1,
            )
            if failures < SESSION_CHECK_FAILURES:
                continue
            live = {}
        else:
            failures = 0
        for connection in connections:
            if live.get(connection.session) != connection.operator:
                log.info("%s's session has ended: closing their websocket", connection.operator)
                connection.ended.set()
