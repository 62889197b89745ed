"""The 3D scene through the service's own port: viser's page and websocket, relayed.

viser listens on a loopback port of the OS's choosing and has no authentication or TLS;
the service relays it, so the browser reaches the scene on the service's origin, behind
its login, and viser admits only websockets that come through here (each with a one-time
admission naming its viewer, :mod:`app.scene.scene_admissions`).

Two ways in, both checked by :func:`scene_access`:

- with the session (cookie or bearer): ``GET /scene/`` (viser's page, one self-contained
  HTML file), ``GET /scene/camera/`` (the same page for a viewport that looks through
  the FR camera), ``GET /scene/{path}`` (anything else viser serves);
- with a ticket (``POST /scene/tickets``, :mod:`app.api.scene_tickets`): the same under
  ``/scene/t/<ticket>/``. The console loads these from another site (the other name of
  the loopback address), where its cookie does not go, so that their rendering runs in a
  process of its own.

viser's client opens its websocket at the page's URL without the query and the trailing
slash (``/scene`` for ``/scene/``, ``/scene/t/<ticket>/camera`` for
``/scene/t/<ticket>/camera/``) with the subprotocol ``viser-v<version>``. The relay
accepts that subprotocol, opens the same to viser and copies frames both ways until one
side closes; viser's close code (1002 on a version mismatch) is passed on. An account may
hold a few scene websockets at once (:mod:`app.api.scene_sockets`; one more is closed
with 4429). While one is open the app's session watch (:mod:`app.api.session_watch`)
checks its session with every other websocket's; a logout, an expiry or the removal of
the operator closes it with 1008 within a second. A browser frame larger than
``MAX_BROWSER_MESSAGE_BYTES`` closes the socket with 1009 before viser sees it.

Every route depends on :func:`scene_access`, the one place that decides who may see
the scene. The routers get the scene from ``app.state.scene`` (a ``CellScene``).
"""

from __future__ import annotations

import asyncio
import contextlib
import gzip
import logging
import re
from dataclasses import dataclass
from functools import partial
from typing import Annotated

import httpx
import websockets
from fastapi import APIRouter, Depends, HTTPException, WebSocket
from starlette.concurrency import run_in_threadpool
from starlette.requests import HTTPConnection, Request
from starlette.responses import Response
from starlette.websockets import WebSocketDisconnect, WebSocketState
from websockets.asyncio.client import ClientConnection
from websockets.asyncio.client import connect as ws_connect
from websockets.typing import Subprotocol

from app.accounts.tokens import token_digest
from app.api.authentication import authenticate, service_of, token_from
from app.api.scene_sockets import SCENE_SOCKETS_PER_CONSOLE, SceneSocket, SceneSockets
from app.api.scene_tickets import SceneTickets
from app.scene.scene_admissions import ADMISSION_HEADER
from app.scene.scene_viewer import SceneViewer
from app.settings import Settings

log = logging.getLogger(__name__)

VIEWS = ("camera",)  # /scene/<view>/: the page again, for a viewport with a preset view
SUBPROTOCOL_PREFIX = "viser-v"
UPSTREAM_TIMEOUT_S = 5.0  # [s] to reach viser on loopback
MAX_UPSTREAM_MESSAGE = 64 * 1024 * 1024  # [bytes] viser sends meshes and images in one message
MAX_BROWSER_MESSAGE_BYTES = 64 * 1024  # [bytes] viser's client sends camera poses and GUI values
SESSION_ENDED = 1008  # close code when the session is gone (as for /ws)
TOO_MANY_SOCKETS = 4429  # close code when the account holds its cap of scene sockets (as for /ws)
#: Loaded by viser's page before its own code: the console's frame cap, frame counter
#: and camera-view styling (static/scene-frame.js).
FRAME_SCRIPT = '<script src="/static/scene-frame.js"></script>'
_HEAD = re.compile(rb"<head[^>]*>", re.IGNORECASE)


@dataclass(frozen=True)
class SceneAccess:
    """Who opened a relay route, and how to check that their session still holds."""

    operator: str
    admin: bool
    session_token: str | None  # None: nothing to re-check (an app without sessions)


def scene_tickets(connection: HTTPConnection) -> SceneTickets:
    """The app's ticket book (made on first use)."""
    state = connection.app.state
    if getattr(state, "scene_tickets", None) is None:
        state.scene_tickets = SceneTickets()
    return state.scene_tickets


async def scene_access(connection: HTTPConnection) -> SceneAccess:
    """Who may see the scene: every request and websocket of the relay depends on this.

    A logged-in operator (session cookie or bearer token, or a ticket of a live session
    in the path), and for a websocket an allowed ``Origin`` too: 401 for a page, a 1008
    close for a websocket. The check is the service's one,
    :func:`app.api.authentication.authenticate`; only where the token comes from (a
    ticket) is the relay's. A ticket whose session is refused is revoked.
    """
    ticket = connection.path_params.get("ticket")
    if ticket is not None:
        tickets = scene_tickets(connection)
        token = tickets.session_token(ticket)
        on_refused = partial(tickets.revoke, ticket)
    else:
        token = token_from(connection.headers, connection.cookies)
        on_refused = None
    session = await run_in_threadpool(authenticate, connection, token, on_refused)
    return SceneAccess(session.operator.name, session.operator.role == "admin", session.token)


def scene_sockets(connection: HTTPConnection) -> SceneSockets:
    """The app's open scene websockets (made on first use; the cap from the settings)."""
    state = connection.app.state
    if getattr(state, "scene_sockets", None) is None:
        service = service_of(connection)
        settings = service.settings if service is not None else Settings()
        consoles = settings.max_sockets_per_operator
        state.scene_sockets = SceneSockets(SCENE_SOCKETS_PER_CONSOLE * consoles)
    return state.scene_sockets


SceneAccessDep = Annotated[SceneAccess, Depends(scene_access)]
router = APIRouter(prefix="/scene", tags=["scene"], dependencies=[Depends(scene_access)])


def _scene(connection: HTTPConnection):
    scene = getattr(connection.app.state, "scene", None)
    if scene is None:
        raise HTTPException(status_code=503, detail="3D scene not running")
    return scene


@router.post("/tickets", include_in_schema=False)
async def issue_ticket(request: Request, access: SceneAccessDep) -> dict:
    """A ticket for the 3D views of this session, and their page URLs."""
    if access.session_token is None:
        raise HTTPException(status_code=409, detail="no session to issue a ticket for")
    ticket = scene_tickets(request).issue(access.session_token)
    return {"ticket": ticket, "cell": f"/scene/t/{ticket}/", "camera": f"/scene/t/{ticket}/camera/"}


@router.get("/", include_in_schema=False)
async def read_scene_page(request: Request) -> Response:
    """viser's page."""
    return await _relay_get(request, "")


@router.get("/t/{ticket}/", include_in_schema=False)
async def read_ticket_page(ticket: str, request: Request) -> Response:
    """viser's page, for a frame with a ticket."""
    return await _relay_get(request, "")


@router.get("/t/{ticket}/{path:path}", include_in_schema=False)
async def read_ticket_file(ticket: str, path: str, request: Request) -> Response:
    """A file viser serves, for a frame with a ticket; ``<view>/`` is the page itself."""
    return await _relay_get(request, "" if path.strip("/") in VIEWS else path)


@router.get("/{path:path}", include_in_schema=False)
async def read_scene_file(path: str, request: Request) -> Response:
    """A file viser serves; ``<view>/`` is the page itself."""
    return await _relay_get(request, "" if path.strip("/") in VIEWS else path)


_pages: dict[int, tuple[bytes, bytes]] = {}  # viser's port -> (page, gzipped page)


async def _relay_get(request: Request, path: str) -> Response:
    port = int(_scene(request).port)
    gzip_ok = "gzip" in request.headers.get("accept-encoding", "")
    headers = {
        "Cache-Control": "no-cache",  # a viser upgrade must never meet a stale page
        "Referrer-Policy": "no-referrer",
    }  # a ticket in the path stays here
    if path == "" and port in _pages:
        page, zipped = _pages[port]
        if gzip_ok:
            headers["Content-Encoding"] = "gzip"
        return Response(zipped if gzip_ok else page, media_type="text/html", headers=headers)
    # Pass gzip through untouched when the browser takes it (the page is 0.8 MB raw).
    encoding = "gzip" if gzip_ok and path else "identity"
    url = f"http://127.0.0.1:{port}/{path}"
    try:
        async with (
            httpx.AsyncClient(timeout=UPSTREAM_TIMEOUT_S) as client,
            client.stream("GET", url, headers={"Accept-Encoding": encoding}) as upstream,
        ):
            body = b"".join([chunk async for chunk in upstream.aiter_raw()])
    except httpx.HTTPError as error:
        log.warning("scene relay: viser unreachable at %s: %s", url, error)
        raise HTTPException(status_code=502, detail="3D scene unreachable") from None
    for name in ("content-type", "content-encoding"):
        if name in upstream.headers:
            headers[name] = upstream.headers[name]
    if path == "" and upstream.status_code == 200:
        page = _with_frame_script(body)  # once per viser start; off the event loop, which
        zipped = await run_in_threadpool(gzip.compress, page, 6)  # also serves /ws input
        _pages.clear()
        _pages[port] = (page, zipped)
        return await _relay_get(request, path)
    return Response(body, status_code=upstream.status_code, headers=headers)


def _with_frame_script(page: bytes) -> bytes:
    """viser's page with :data:`FRAME_SCRIPT` first in its head."""
    head = _HEAD.search(page)
    at = head.end() if head else 0
    return page[:at] + FRAME_SCRIPT.encode() + page[at:]


@router.websocket("")
@router.websocket("/")
@router.websocket("/t/{ticket}")
@router.websocket("/t/{ticket}/")
@router.websocket("/t/{ticket}/{view}")
@router.websocket("/{view}")
async def relay_scene_websocket(websocket: WebSocket, access: SceneAccessDep, view: str = "") -> None:
    """Relay a browser's viser websocket to viser and back, as long as its session holds."""
    scene = getattr(websocket.app.state, "scene", None)
    offered = websocket.scope.get("subprotocols") or []
    subprotocol = next((p for p in offered if p.startswith(SUBPROTOCOL_PREFIX)), None)
    if scene is None or subprotocol is None or (view and view not in VIEWS):
        await websocket.close(code=1008)  # before accept: the handshake is refused (403)
        return
    sockets = scene_sockets(websocket)
    digest = token_digest(access.session_token) if access.session_token else ""
    socket = sockets.open(access.operator, digest)
    if socket is None:
        await websocket.accept(subprotocol=subprotocol)
        reason = f"{access.operator} has {sockets.per_operator} scene views open, the most allowed"
        await websocket.close(code=TOO_MANY_SOCKETS, reason=reason[:120])
        return
    try:
        await _relay(websocket, access, view, subprotocol, scene, socket)
    finally:
        sockets.close(socket)


async def _relay(
    websocket: WebSocket, access: SceneAccess, view: str, subprotocol: str, scene, socket: SceneSocket
) -> None:
    viewer = SceneViewer(access.operator, access.admin, "camera" if view == "camera" else "cell")
    try:
        upstream = await ws_connect(
            f"ws://127.0.0.1:{scene.port}/",
            subprotocols=[Subprotocol(subprotocol)],
            additional_headers={ADMISSION_HEADER: scene.admit(viewer)},
            open_timeout=UPSTREAM_TIMEOUT_S,
            max_size=MAX_UPSTREAM_MESSAGE,
            compression=None,
        )
    except (OSError, TimeoutError, websockets.InvalidHandshake) as error:
        log.warning("scene relay: cannot open viser's websocket: %s", error)
        await websocket.close(code=1011)
        return
    await websocket.accept(subprotocol=subprotocol)
    await _pipe(websocket, upstream, socket)


async def _pipe(browser: WebSocket, upstream: ClientConnection, socket: SceneSocket) -> None:
    """Copy frames both ways until either side closes or the session ends, then close
    the other."""
    ending: list[tuple[int, str]] = []  # the close the browser gets, if not viser's

    async def browser_to_viser() -> None:
        while True:
            message = await browser.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            if data is None:  # viser's client sends binary frames only
                ending.append((1003, "binary frames only"))
                return
            if len(data) > MAX_BROWSER_MESSAGE_BYTES:
                ending.append((1009, "message too big"))
                return
            await upstream.send(data)

    async def viser_to_browser() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await browser.send_bytes(data)
            else:
                await browser.send_text(data)

    async def watch_session() -> None:
        await socket.ended.wait()  # set by the app's session watch
        ending.append((SESSION_ENDED, "session ended"))

    tasks = [
        asyncio.create_task(browser_to_viser()),
        asyncio.create_task(viser_to_browser()),
        asyncio.create_task(watch_session()),
    ]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(
                asyncio.CancelledError, websockets.ConnectionClosed, WebSocketDisconnect, RuntimeError
            ):
                await task
        await upstream.close()
        if browser.client_state == WebSocketState.CONNECTED:
            if ending:
                code, reason = ending[0]
            else:
                code = upstream.close_code if upstream.close_code not in (None, 1005, 1006) else 1000
                reason = upstream.close_reason or ""
            with contextlib.suppress(RuntimeError, WebSocketDisconnect):
                await browser.close(code=code, reason=reason)
