"""The 3D scene through the service's own port: viser's page and websocket, relayed.

viser listens on loopback only and has no authentication or TLS; the service relays
it, so the browser reaches the scene on the service's origin, behind its login.

- ``GET /scene/`` serves viser's page (one self-contained HTML file) and
  ``GET /scene/{path}`` anything else viser serves; ``/scene/camera/`` is the same
  page for a viewport that looks through the FR camera.
- viser's client opens its websocket at the page's URL without the query and the
  trailing slash (``ws(s)://host/scene`` for the page ``/scene/``; ``/scene/camera``
  for ``/scene/camera/``) with the subprotocol ``viser-v<version>``. The relay accepts
  that subprotocol, opens the same to viser and copies frames both ways until one side
  closes; viser's close code (1002 on a version mismatch) is passed on.

Every route depends on :func:`scene_access`, the one place that decides who may see
the scene. The routers get the scene from ``app.state.scene`` (a ``CellScene``).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging

import httpx
import websockets
from fastapi import APIRouter, Depends, HTTPException, WebSocket, WebSocketException
from starlette.requests import HTTPConnection, Request
from starlette.responses import Response
from starlette.websockets import WebSocketDisconnect, WebSocketState
from websockets.asyncio.client import ClientConnection
from websockets.asyncio.client import connect as ws_connect

log = logging.getLogger(__name__)

VIEWS = ("camera",)  # /scene/<view>/: the page again, for a viewport with a preset view
SUBPROTOCOL_PREFIX = "viser-v"
UPSTREAM_TIMEOUT_S = 5.0  # [s] to reach viser on loopback
MAX_UPSTREAM_MESSAGE = 64 * 1024 * 1024  # [bytes] viser sends meshes and images in one message


async def scene_access(connection: HTTPConnection) -> None:
    """Who may see the scene: every request and websocket of the relay depends on this.

    A logged-in operator (session cookie or bearer token), and for a websocket an allowed
    ``Origin`` too (as for ``/ws``): 401 for a page, a 1008 close for a websocket.
    """
    from app.api.deps import token_from
    from app.api.websocket import origin_allowed

    service = getattr(connection.app.state, "service", None)
    token = token_from(connection.headers, connection.cookies)
    operator = service.repository.session_operator(token) if service and token else None
    is_websocket = connection.scope["type"] == "websocket"
    if is_websocket and service is not None and not origin_allowed(
        connection, service.settings.allowed_origins
    ):
        raise WebSocketException(code=1008, reason="origin not allowed")
    if operator is None:
        if is_websocket:
            raise WebSocketException(code=1008, reason="log in first")
        raise HTTPException(status_code=401, detail="log in first")


router = APIRouter(prefix="/scene", tags=["scene"], dependencies=[Depends(scene_access)])


def _scene_port(connection: HTTPConnection) -> int:
    scene = getattr(connection.app.state, "scene", None)
    if scene is None:
        raise HTTPException(status_code=503, detail="3D scene not running")
    return int(scene.port)


@router.get("/", include_in_schema=False)
async def read_scene_page(request: Request) -> Response:
    """viser's page."""
    return await _relay_get(request, "")


@router.get("/{path:path}", include_in_schema=False)
async def read_scene_file(path: str, request: Request) -> Response:
    """A file viser serves; ``<view>/`` is the page itself."""
    return await _relay_get(request, "" if path.strip("/") in VIEWS else path)


async def _relay_get(request: Request, path: str) -> Response:
    port = _scene_port(request)
    # Pass gzip through untouched when the browser takes it (the page is 0.8 MB raw).
    encoding = "gzip" if "gzip" in request.headers.get("accept-encoding", "") else "identity"
    url = f"http://127.0.0.1:{port}/{path}"
    try:
        async with httpx.AsyncClient(timeout=UPSTREAM_TIMEOUT_S) as client, client.stream(
            "GET", url, headers={"Accept-Encoding": encoding}
        ) as upstream:
            body = b"".join([chunk async for chunk in upstream.aiter_raw()])
    except httpx.HTTPError as error:
        log.warning("scene relay: viser unreachable at %s: %s", url, error)
        raise HTTPException(status_code=502, detail="3D scene unreachable") from None
    headers = {"Cache-Control": "no-cache"}  # a viser upgrade must never meet a stale page
    for name in ("content-type", "content-encoding"):
        if name in upstream.headers:
            headers[name] = upstream.headers[name]
    return Response(body, status_code=upstream.status_code, headers=headers)


@router.websocket("")
@router.websocket("/")
@router.websocket("/{view}")
async def relay_scene_websocket(websocket: WebSocket, view: str = "") -> None:
    """Relay a browser's viser websocket to viser and back."""
    scene = getattr(websocket.app.state, "scene", None)
    offered = websocket.scope.get("subprotocols") or []
    subprotocol = next((p for p in offered if p.startswith(SUBPROTOCOL_PREFIX)), None)
    if scene is None or subprotocol is None or (view and view not in VIEWS):
        await websocket.close(code=1008)  # before accept: the handshake is refused (403)
        return
    try:
        upstream = await ws_connect(
            f"ws://127.0.0.1:{scene.port}/", subprotocols=[subprotocol],  # type: ignore[list-item]
            open_timeout=UPSTREAM_TIMEOUT_S, max_size=MAX_UPSTREAM_MESSAGE, compression=None,
        )
    except (OSError, TimeoutError, websockets.InvalidHandshake) as error:
        log.warning("scene relay: cannot open viser's websocket: %s", error)
        await websocket.close(code=1011)
        return
    if view == "camera":
        scene.follow_connection_from(upstream.local_address[1])
    await websocket.accept(subprotocol=subprotocol)
    await _pipe(websocket, upstream)


async def _pipe(browser: WebSocket, upstream: ClientConnection) -> None:
    """Copy frames both ways until either side closes, then close the other."""

    async def browser_to_viser() -> None:
        while True:
            message = await browser.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text", ""))

    async def viser_to_browser() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await browser.send_bytes(data)
            else:
                await browser.send_text(data)

    tasks = [asyncio.create_task(browser_to_viser()), asyncio.create_task(viser_to_browser())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, websockets.ConnectionClosed,
                                     WebSocketDisconnect, RuntimeError):
                await task
        await upstream.close()
        if browser.client_state == WebSocketState.CONNECTED:
            code = upstream.close_code if upstream.close_code not in (None, 1005, 1006) else 1000
            with contextlib.suppress(RuntimeError, WebSocketDisconnect):
                await browser.close(code=code, reason=upstream.close_reason or "")
