"""Who is logged in: the one session check of REST routes, ``/ws`` and the scene relay.

A request or websocket carries its session token as ``Authorization: Bearer <token>``
or in the ``lcp_session`` cookie (the bearer header wins). :func:`authenticate` is the
check: for a websocket it first wants an allowed ``Origin`` (CORS does not cover
websockets, so this is the only guard against another site's page using the operator's
cookie), then a known, unexpired session in the database. It refuses an HTTP request
with 401 and ``WWW-Authenticate: Bearer``, a websocket with a 1008 close before the
handshake completes (the client sees 403).

:func:`current_session` is that check as a FastAPI dependency, for HTTP routes and
websocket routes alike (it is typed on starlette's ``HTTPConnection``). It is a plain
function, so FastAPI runs it in its threadpool: the database lookup never blocks the
event loop. Async code that checks a session itself (the scene relay's tickets) calls
:func:`authenticate` through ``run_in_threadpool``; open websockets are re-checked all at
once by :mod:`app.api.session_watch`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, WebSocketException
from starlette.requests import HTTPConnection

from app.service import Service
from app.store.repository import OperatorRecord

SESSION_COOKIE = "lcp_session"
NOT_LOGGED_IN = "log in first"
ORIGIN_REFUSED = "origin not allowed"
POLICY_VIOLATION = 1008  # websocket close code of a refused handshake (RFC 6455, 7.4.1)


@dataclass(frozen=True)
class OperatorSession:
    """A valid session: its operator and the token that proved it."""

    operator: OperatorRecord
    token: str


def token_from(headers: Mapping[str, str], cookies: Mapping[str, str]) -> str | None:
    """The session token of a request: ``Authorization: Bearer`` first, then the cookie."""
    authorization = headers.get("authorization", "")
    scheme, _, value = authorization.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip()
    return cookies.get(SESSION_COOKIE) or None


def origin_allowed(connection: HTTPConnection, allowed: list[str]) -> bool:
    """No Origin (not a browser), the service's own origin, or one on the allow-list."""
    origin = connection.headers.get("origin")
    if origin is None:
        return True
    host = connection.headers.get("host", "")
    return origin in {f"http://{host}", f"https://{host}"} or origin in allowed


def service_of(connection: HTTPConnection) -> Service | None:
    """The service of the app (None in an app built without one: nobody is logged in)."""
    return getattr(connection.app.state, "service", None)


def find_session(service: Service | None, token: str | None) -> OperatorSession | None:
    """The session ``token`` opens, or None (no token, unknown, expired, logged out).

    Blocking (a database lookup): call it off the event loop.
    """
    if service is None or not token:
        return None
    operator = service.repository.session_operator(token)
    return None if operator is None else OperatorSession(operator, token)


def refusal(connection: HTTPConnection, reason: str) -> HTTPException | WebSocketException:
    """The error that refuses ``connection``: a 1008 close for a websocket, else 401."""
    if connection.scope["type"] == "websocket":
        return WebSocketException(code=POLICY_VIOLATION, reason=reason)
    return HTTPException(401, reason, headers={"WWW-Authenticate": "Bearer"})


def authenticate(
    connection: HTTPConnection, token: str | None, on_refused: Callable[[], None] | None = None
) -> OperatorSession:
    """The session of ``connection`` given its ``token``; raises :func:`refusal` without one.

    A websocket must come from an allowed ``Origin`` first (checked before the database
    is asked). ``on_refused`` runs when the session (not the origin) is refused. Blocking:
    call it off the event loop.
    """
    service = service_of(connection)
    if connection.scope["type"] == "websocket":
        allowed = service.settings.allowed_origins if service is not None else []
        if not origin_allowed(connection, allowed):
            raise refusal(connection, ORIGIN_REFUSED)
    session = find_session(service, token)
    if session is None:
        if on_refused is not None:
            on_refused()
        raise refusal(connection, NOT_LOGGED_IN)
    return session


def current_session(connection: HTTPConnection) -> OperatorSession:
    """Dependency: the session of the request or websocket (bearer header or cookie).

    Sync on purpose: FastAPI runs it in its threadpool, off the event loop.
    """
    return authenticate(connection, token_from(connection.headers, connection.cookies))


CurrentSession = Annotated[OperatorSession, Depends(current_session)]
