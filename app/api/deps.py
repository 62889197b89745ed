"""Dependencies of the routes: the running service and the logged-in operator."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, HTTPException, Request

from app.service import Service
from app.store.repository import OperatorRecord

SESSION_COOKIE = "lcp_session"


def get_service(request: Request) -> Service:
    """The service built in the lifespan."""
    return request.app.state.service


ServiceDep = Annotated[Service, Depends(get_service)]


def token_from(headers, cookies) -> str | None:
    """The session token of a request: ``Authorization: Bearer`` first, then the cookie."""
    authorization = headers.get("authorization", "")
    scheme, _, value = authorization.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip()
    return cookies.get(SESSION_COOKIE) or None


def current_operator(request: Request, service: ServiceDep) -> OperatorRecord:
    """The operator of the request's session; 401 without a valid one."""
    token = token_from(request.headers, request.cookies)
    operator = service.repository.session_operator(token) if token else None
    if operator is None:
        raise HTTPException(401, "log in first", headers={"WWW-Authenticate": "Bearer"})
    return operator


CurrentOperator = Annotated[OperatorRecord, Depends(current_operator)]


def admin_operator(operator: CurrentOperator) -> OperatorRecord:
    """The operator, if an admin; 403 otherwise."""
    if operator.role != "admin":
        raise HTTPException(403, "only an admin may do this")
    return operator


AdminOperator = Annotated[OperatorRecord, Depends(admin_operator)]
