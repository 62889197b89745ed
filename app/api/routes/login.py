"""``POST /api/login``, ``POST /api/logout``, ``GET /api/me`` and the one-time login link."""

from __future__ import annotations

import logging
import math
from datetime import timedelta

from fastapi import APIRouter, HTTPException, Request, Response
from fastapi.responses import RedirectResponse
from starlette.concurrency import run_in_threadpool

from app.accounts.passwords import verify_password
from app.accounts.tokens import new_token, token_digest
from app.api.authentication import find_session, token_from
from app.api.deps import SESSION_COOKIE, CurrentOperator, CurrentSession, ServiceDep
from app.api.messages import LoginAnswer, LoginRequest, LoginStatus, OperatorInfo

router = APIRouter(prefix="/api", tags=["login"])
log = logging.getLogger(__name__)
DEVICE_COOKIE = "lcp_device"  # a browser that logged in before (app/accounts/login_limiter.py)
DEVICE_COOKIE_DAYS = 30


def _set_cookie(response: Response, service, token: str) -> None:
    response.set_cookie(
        SESSION_COOKIE,
        token,
        max_age=int(service.settings.session_hours * 3600),
        httponly=True,
        samesite="strict",
        secure=service.settings.secure_cookies,
        path="/",
    )


def _open_session(service, name: str) -> str:
    token = new_token()
    service.repository.create_session(name, token, timedelta(hours=service.settings.session_hours))
    return token


@router.get("/login", response_model=LoginStatus)
def read_login(request: Request, service: ServiceDep) -> LoginStatus:
    """Whether this request has a valid session (never 401: the console asks it first)."""
    session = find_session(service, token_from(request.headers, request.cookies))
    if session is None:
        return LoginStatus(logged_in=False)
    operator = session.operator
    return LoginStatus(logged_in=True, operator=OperatorInfo(name=operator.name, role=operator.role))


@router.post("/login", response_model=LoginAnswer)
def create_login(
    body: LoginRequest, request: Request, response: Response, service: ServiceDep
) -> LoginAnswer:
    """Log in: answers a token and sets an HttpOnly, SameSite=Strict session cookie.

    Failed logins are throttled (``app/accounts/login_limiter.py``): 429 with
    ``Retry-After`` while the account (or this address) is in back-off, whatever the
    password; a browser that logged in as this operator before (its device cookie) is
    not held by the back-off that others' guesses set.
    """
    address = request.client.host if request.client else "?"
    device = request.cookies.get(DEVICE_COOKIE)
    limiter = service.login_limiter
    wait = limiter.attempt(body.name, address, device)
    if wait > 0:
        log.warning("login for %r from %r refused: in back-off for %.1f s", body.name, address, wait)
        raise HTTPException(
            429,
            f"too many failed logins; try again in {math.ceil(wait)} s",
            headers={"Retry-After": str(math.ceil(wait))},
        )
    stored = service.repository.password_hash(body.name)
    if not verify_password(body.password, stored):
        log.warning("failed login for %r from %r", body.name, address)
        raise HTTPException(401, "wrong operator name or password")
    device = limiter.succeeded(body.name, address, device)
    operator = service.repository.operator(body.name)
    assert operator is not None
    token = _open_session(service, operator.name)
    _set_cookie(response, service, token)
    response.set_cookie(
        DEVICE_COOKIE,
        device,
        max_age=DEVICE_COOKIE_DAYS * 86400,
        httponly=True,
        samesite="strict",
        secure=service.settings.secure_cookies,
        path="/api/login",
    )
    return LoginAnswer(token=token, operator=operator.name, role=operator.role)


@router.post("/logout", status_code=204)
async def delete_login(request: Request, service: ServiceDep, session: CurrentSession) -> Response:
    """End this session (its token stops working), close its console connections (the
    robots halt if one of them was in control) and its video, and clear the cookie."""
    await run_in_threadpool(service.repository.end_session, session.token)
    digest = token_digest(session.token)
    request.app.state.hub.end_session(digest)
    if (video := getattr(request.app.state, "video", None)) is not None:
        video.viewers.end_session(digest)
    response = Response(status_code=204)
    response.delete_cookie(SESSION_COOKIE, path="/")
    return response


@router.get("/me", response_model=OperatorInfo)
def read_me(operator: CurrentOperator) -> OperatorInfo:
    """Who is logged in."""
    return OperatorInfo(name=operator.name, role=operator.role)


@router.get("/login/link", include_in_schema=False)
def read_login_link(token: str, service: ServiceDep) -> Response:
    """Use a one-time login link (printed at first start): sets the cookie, opens the console.

    Only a login link works here, once: a session token is refused (it would renew itself).
    """
    operator = service.repository.use_login_link(token)
    if operator is None:
        raise HTTPException(401, "this login link is unknown, used or expired")
    response = RedirectResponse("/", status_code=303)
    _set_cookie(response, service, _open_session(service, operator.name))
    return response
