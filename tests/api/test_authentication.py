"""One session check for every way in: a REST route, ``/ws`` and the scene relay (its
page and its websocket) each refuse no token, a bad token, an expired token and a
logged-out token, and accept a valid one by cookie and by ``Authorization: Bearer``.

The real app (lifespan included: control core, 3D scene on loopback) on a temp SQLite
file, through starlette's test client.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterator
from datetime import timedelta

import pytest
import viser
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect
from support.app_client import app_client
from support.auth_helpers import bearer, login

from app.accounts.tokens import new_token
from app.api.authentication import SESSION_COOKIE

VISER_SUBPROTOCOL = f"viser-v{viser.__version__}"
REST_ROUTES = ("/api/me", "/api/state")  # a route's own dependency, a router's dependency
MAX_FRAMES = 10_000  # frames read while waiting for a close, before the test gives up


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[TestClient]:
    """The app on its own data folder, without a cookie jar of its own in use."""
    with app_client(tmp_path_factory.mktemp("authentication"), control_process=False) as test_client:
        yield test_client


def _fresh_token(client: TestClient) -> str:
    """A valid session token (the login's cookie is dropped: each test sends its own)."""
    token = login(client)
    client.cookies.clear()
    return token


def _expired_token(client: TestClient) -> str:
    token = new_token()
    client.app.state.service.repository.create_session("admin", token, timedelta(seconds=-1))
    return token


def _logged_out_token(client: TestClient) -> str:
    token = _fresh_token(client)
    assert client.post("/api/logout", headers=bearer(token)).status_code == 204
    client.cookies.clear()  # the logout's cookie deletion
    return token


def _cookie(token: str) -> dict[str, str]:
    return {"Cookie": f"{SESSION_COOKIE}={token}"}


REFUSED_TOKENS: dict[str, Callable[[TestClient], str]] = {
    "bad": lambda _client: "not-a-session-token",
    "expired": _expired_token,
    "logged out": _logged_out_token,
}
CARRIERS = {"cookie": _cookie, "bearer": bearer}


def _refused_credentials() -> list:
    cases = [pytest.param(None, None, id="no token")]
    for kind in REFUSED_TOKENS:
        for carrier in CARRIERS:
            cases.append(pytest.param(kind, carrier, id=f"{kind} token by {carrier}"))
    return cases


def _headers(client: TestClient, kind: str | None, carrier: str | None) -> dict[str, str]:
    if kind is None:
        return {}
    return CARRIERS[carrier](REFUSED_TOKENS[kind](client))


def _refused_http(answer) -> None:
    assert answer.status_code == 401, answer.text
    assert answer.headers["www-authenticate"] == "Bearer"


def _refused_websocket(
    client: TestClient, path: str, headers: dict[str, str], subprotocols: list[str] | None = None
) -> WebSocketDisconnect:
    with (
        pytest.raises(WebSocketDisconnect) as refused,
        client.websocket_connect(path, headers=headers, subprotocols=subprotocols),
    ):
        pass
    assert refused.value.code == 1008
    return refused.value


# -- refusals ---------------------------------------------------------------------------


@pytest.mark.parametrize(("kind", "carrier"), _refused_credentials())
@pytest.mark.parametrize("path", REST_ROUTES)
def test_a_rest_route_refuses(client, path, kind, carrier):
    _refused_http(client.get(path, headers=_headers(client, kind, carrier)))


@pytest.mark.parametrize(("kind", "carrier"), _refused_credentials())
def test_the_console_websocket_refuses(client, kind, carrier):
    refused = _refused_websocket(client, "/ws", _headers(client, kind, carrier))
    assert refused.reason == "log in first"


@pytest.mark.parametrize(("kind", "carrier"), _refused_credentials())
def test_the_scene_page_refuses(client, kind, carrier):
    _refused_http(client.get("/scene/", headers=_headers(client, kind, carrier)))


@pytest.mark.parametrize(("kind", "carrier"), _refused_credentials())
def test_the_scene_websocket_refuses(client, kind, carrier):
    refused = _refused_websocket(client, "/scene", _headers(client, kind, carrier), [VISER_SUBPROTOCOL])
    assert refused.reason == "log in first"


@pytest.mark.parametrize("kind", list(REFUSED_TOKENS))
def test_logout_refuses_and_login_status_says_logged_out(client, kind):
    headers = bearer(REFUSED_TOKENS[kind](client))
    _refused_http(client.post("/api/logout", headers=headers))
    status = client.get("/api/login", headers=headers)
    assert status.status_code == 200 and status.json()["logged_in"] is False


@pytest.mark.parametrize(("path", "subprotocols"), [("/ws", None), ("/scene", [VISER_SUBPROTOCOL])])
@pytest.mark.parametrize("with_token", [False, True])
def test_a_foreign_origin_is_refused_before_the_session_is_looked_at(client, path, subprotocols, with_token):
    headers = {"Origin": "https://evil.example"}
    if with_token:
        headers |= bearer(_fresh_token(client))
    refused = _refused_websocket(client, path, headers, subprotocols)
    assert refused.reason == "origin not allowed"


# -- acceptance -------------------------------------------------------------------------


@pytest.mark.parametrize("carrier", list(CARRIERS))
@pytest.mark.parametrize("path", REST_ROUTES)
def test_a_rest_route_accepts_a_valid_session(client, path, carrier):
    answer = client.get(path, headers=CARRIERS[carrier](_fresh_token(client)))
    assert answer.status_code == 200, answer.text
    if path == "/api/me":
        assert answer.json() == {"name": "admin", "role": "admin", "in_population": True}


@pytest.mark.parametrize("carrier", list(CARRIERS))
def test_the_console_websocket_accepts_a_valid_session(client, carrier):
    headers = CARRIERS[carrier](_fresh_token(client)) | {"Origin": "http://testserver"}
    with client.websocket_connect("/ws", headers=headers) as socket:
        state = socket.receive_json()
        assert state["type"] == "state"


@pytest.mark.parametrize("carrier", list(CARRIERS))
def test_the_scene_page_accepts_a_valid_session(client, carrier):
    page = client.get("/scene/", headers=CARRIERS[carrier](_fresh_token(client)))
    assert page.status_code == 200
    assert page.text.lower().startswith("<!doctype html")


@pytest.mark.parametrize("carrier", list(CARRIERS))
def test_the_scene_websocket_accepts_a_valid_session(client, carrier):
    headers = CARRIERS[carrier](_fresh_token(client))
    with client.websocket_connect("/scene", headers=headers, subprotocols=[VISER_SUBPROTOCOL]) as socket:
        assert socket.accepted_subprotocol == VISER_SUBPROTOCOL
        frame = socket.receive_bytes()  # viser's scene, relayed
        assert len(frame) > 16


def test_login_status_and_logout_accept_a_valid_session(client):
    token = _fresh_token(client)
    status = client.get("/api/login", headers=_cookie(token)).json()
    assert status == {
        "logged_in": True,
        "operator": {"name": "admin", "role": "admin", "in_population": True},
    }
    assert client.post("/api/logout", headers=_cookie(token)).status_code == 204
    client.cookies.clear()
    _refused_http(client.get("/api/me", headers=_cookie(token)))


def test_the_bearer_header_wins_over_the_cookie(client):
    headers = bearer("not-a-session-token") | _cookie(_fresh_token(client))
    _refused_http(client.get("/api/me", headers=headers))
    headers = bearer(_fresh_token(client)) | _cookie("not-a-session-token")
    assert client.get("/api/me", headers=headers).status_code == 200


# -- open websockets: the same lookup, again and again ----------------------------------


def _closed(receive: Callable[[], object]) -> WebSocketDisconnect:
    """The close that ends a websocket that is streaming."""
    for _ in range(MAX_FRAMES):
        try:
            receive()
        except WebSocketDisconnect as closed:
            return closed
    pytest.fail(f"still open after {MAX_FRAMES} frames")


def test_an_open_console_websocket_closes_once_its_session_ends(client):
    token = _fresh_token(client)
    with client.websocket_connect("/ws", headers=bearer(token)) as socket:
        assert socket.receive_json()["type"] == "state"
        client.app.state.service.repository.end_session(token)  # a logout elsewhere
        closed = _closed(socket.receive_text)
    assert closed.code == 1008


def test_an_open_scene_websocket_closes_once_its_session_ends(client):
    token = _fresh_token(client)
    with client.websocket_connect(
        "/scene", headers=_cookie(token), subprotocols=[VISER_SUBPROTOCOL]
    ) as socket:
        socket.receive_bytes()
        client.app.state.service.repository.end_session(token)  # a logout elsewhere
        closed = _closed(socket.receive_bytes)
    assert closed.code == 1008


# -- off the event loop -----------------------------------------------------------------


def test_no_session_lookup_runs_on_the_event_loop(client, monkeypatch):
    repository = client.app.state.service.repository
    lookup = repository.session_operator
    on_the_loop: list[bool] = []

    def watched(token: str):
        try:
            asyncio.get_running_loop()
        except RuntimeError:
            on_the_loop.append(False)
        else:
            on_the_loop.append(True)
        return lookup(token)

    monkeypatch.setattr(repository, "session_operator", watched)
    token = _fresh_token(client)
    assert client.get("/api/state", headers=bearer(token)).status_code == 200
    assert client.get("/scene/", headers=_cookie(token)).status_code == 200
    with client.websocket_connect("/ws", headers=bearer(token)) as socket:
        socket.receive_json()
    with client.websocket_connect(
        "/scene", headers=bearer(token), subprotocols=[VISER_SUBPROTOCOL]
    ) as socket:
        socket.receive_bytes()
    _refused_websocket(client, "/ws", bearer("not-a-session-token"))
    assert len(on_the_loop) >= 5, "every way in looked the session up"
    assert not any(on_the_loop), "a session lookup ran on the event loop"
