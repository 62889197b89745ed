"""Dependencies of the routes: the running service and the logged-in operator.

The session check itself is :mod:`app.api.authentication` (shared with ``/ws`` and the
scene relay); its names are re-exported here.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, HTTPException, Request

from app.api.authentication import (
    SESSION_COOKIE,
    CurrentSession,
    OperatorSession,
    authenticate,
    current_session,
    token_from,
)
from app.service import Service
from app.store.repository import OperatorRecord

__all__ = [
    "SESSION_COOKIE",
    "AdminOperator",
    "CurrentOperator",
    "CurrentSession",
    "OperatorSession",
    "ServiceDep",
    "admin_operator",
    "authenticate",
    "current_operator",
    "current_session",
    "get_service",
    "token_from",
]


def get_service(request: Request) -> Service:
    """The service built in the lifespan."""
    return request.app.state.service


ServiceDep = Annotated[Service, Depends(get_service)]


async def current_operator(session: CurrentSession) -> OperatorRecord:
    """The operator of the request's session; 401 without a valid one."""
    return session.operator


CurrentOperator = Annotated[OperatorRecord, Depends(current_operator)]


def admin_operator(operator: CurrentOperator) -> OperatorRecord:
    """The operator, if an admin; 403 otherwise."""
    if operator.role != "admin":
        raise HTTPException(403, "only an admin may do this")
    return operator


AdminOperator = Annotated[OperatorRecord, Depends(admin_operator)]
