"""The relay serves viser's page and websocket through the service's own port."""

from __future__ import annotations

import asyncio
from collections.abc import Iterator

import httpx
import pytest
import viser
import websockets
from fastapi import FastAPI, HTTPException, WebSocketException
from starlette.requests import HTTPConnection
from support.scene_helpers import RelayServer

from app.api import scene_relay
from app.api.scene_sockets import SCENE_SOCKETS_PER_CONSOLE
from app.scene import CellScene
from app.settings import Settings

SUBPROTOCOL = f"viser-v{viser.__version__}"


def test_scene_page_is_viser_html(relay: RelayServer) -> None:
    page = httpx.get(relay.http + "/scene/", timeout=10)
    assert page.status_code == 200
    assert page.headers["content-type"].startswith("text/html")
    assert page.headers["cache-control"] == "no-cache"
    assert page.text.lower().startswith("<!doctype html")


def test_scene_page_passes_gzip_through(relay: RelayServer) -> None:
    page = httpx.get(relay.http + "/scene/", headers={"Accept-Encoding": "gzip"}, timeout=10)
    assert page.headers["content-encoding"] == "gzip"
    assert page.text.lower().startswith("<!doctype html")  # httpx decodes it


def test_scene_without_slash_redirects_to_the_page(relay: RelayServer) -> None:
    page = httpx.get(relay.http + "/scene", follow_redirects=True, timeout=10)
    assert page.status_code == 200
    assert str(page.url).endswith("/scene/")


def test_camera_view_page_is_the_same_page(relay: RelayServer) -> None:
    page = httpx.get(relay.http + "/scene/camera/", timeout=10)
    assert page.status_code == 200
    assert page.text == httpx.get(relay.http + "/scene/", timeout=10).text


def test_unknown_scene_file_is_not_found(relay: RelayServer) -> None:
    assert httpx.get(relay.http + "/scene/no-such-file.js", timeout=10).status_code == 404


async def _first_messages(url: str, count: int) -> tuple[str | None, list[bytes]]:
    async with websockets.connect(url, subprotocols=[SUBPROTOCOL]) as ws:
        messages = [await asyncio.wait_for(ws.recv(), 10) for _ in range(count)]
        return ws.subprotocol, messages


@pytest.mark.parametrize("path", ["/scene", "/scene/"])
def test_websocket_is_relayed_with_viser_subprotocol(relay: RelayServer, path: str) -> None:
    subprotocol, messages = asyncio.run(_first_messages(relay.ws + path, 3))
    assert subprotocol == SUBPROTOCOL
    assert all(isinstance(m, bytes) and len(m) > 16 for m in messages)  # viser's binary frames


def test_an_account_holds_at_most_its_cap_of_scene_websockets(relay: RelayServer) -> None:
    cap = SCENE_SOCKETS_PER_CONSOLE * Settings().max_sockets_per_operator

    async def scenario() -> tuple[list[int | None], int | None, str, bool]:
        held = [await websockets.connect(relay.ws + "/scene", subprotocols=[SUBPROTOCOL]) for _ in range(cap)]
        for ws in held:
            await asyncio.wait_for(ws.recv(), 10)  # each is relayed
        async with websockets.connect(relay.ws + "/scene", subprotocols=[SUBPROTOCOL]) as extra:
            with pytest.raises(websockets.ConnectionClosed):
                await asyncio.wait_for(extra.recv(), 10)
        codes = [ws.close_code for ws in held]  # still open
        await held.pop().close()
        await asyncio.sleep(0.3)
        async with websockets.connect(relay.ws + "/scene", subprotocols=[SUBPROTOCOL]) as again:
            relayed = isinstance(await asyncio.wait_for(again.recv(), 10), bytes)
        for ws in held:
            await ws.close()
        return codes, extra.close_code, extra.close_reason or "", relayed

    codes, code, reason, relayed_after_one_closed = asyncio.run(scenario())
    assert codes == [None] * cap
    assert code == scene_relay.TOO_MANY_SOCKETS and f"{cap} scene views open" in reason
    assert relayed_after_one_closed


def test_websocket_without_viser_subprotocol_is_refused(relay: RelayServer) -> None:
    async def connect() -> None:
        async with websockets.connect(relay.ws + "/scene"):
            pass

    with pytest.raises(websockets.InvalidStatus):
        asyncio.run(connect())


def test_viser_version_mismatch_close_reaches_the_browser(relay: RelayServer) -> None:
    async def connect() -> int | None:
        async with websockets.connect(relay.ws + "/scene", subprotocols=["viser-v0.0.0"]) as ws:
            with pytest.raises(websockets.ConnectionClosed):
                await asyncio.wait_for(ws.recv(), 10)
            return ws.close_code

    assert asyncio.run(connect()) == 1002


@pytest.fixture
def sceneless_relay() -> Iterator[RelayServer]:
    app = FastAPI()
    app.include_router(scene_relay.router)
    app.dependency_overrides[scene_relay.scene_access] = _allow
    server = RelayServer(app)
    yield server
    server.stop()


def test_relay_without_a_scene_answers_unavailable(sceneless_relay: RelayServer) -> None:
    assert httpx.get(sceneless_relay.http + "/scene/", timeout=10).status_code == 503

    async def connect() -> None:
        async with websockets.connect(sceneless_relay.ws + "/scene", subprotocols=[SUBPROTOCOL]):
            pass

    with pytest.raises(websockets.InvalidStatus):
        asyncio.run(connect())


async def _allow() -> None:
    return None


async def _deny(connection: HTTPConnection) -> None:
    if connection.scope["type"] == "websocket":
        raise WebSocketException(code=1008)
    raise HTTPException(status_code=401, detail="log in first")


@pytest.fixture
def guarded_relay(scene: CellScene) -> Iterator[RelayServer]:
    app = FastAPI()
    app.include_router(scene_relay.router)
    app.state.scene = scene
    app.dependency_overrides[scene_relay.scene_access] = _deny
    server = RelayServer(app)
    yield server
    server.stop()


def test_every_relay_route_depends_on_scene_access(guarded_relay: RelayServer) -> None:
    for path in ("/scene/", "/scene/camera/", "/scene/index.html"):
        assert httpx.get(guarded_relay.http + path, timeout=10).status_code == 401

    async def connect(path: str) -> None:
        async with websockets.connect(guarded_relay.ws + path, subprotocols=[SUBPROTOCOL]):
            pass

    for path in ("/scene", "/scene/", "/scene/camera"):
        with pytest.raises(websockets.InvalidStatus):
            asyncio.run(connect(path))
