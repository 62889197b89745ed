"""Accounts: login, sessions, the first admin, operators, refusals."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from support.auth_helpers import ADMIN_PASSWORD, bearer, login

from app.main import create_app
from app.settings import Settings

PROTECTED = [
    ("get", "/api/state"),
    ("get", "/api/tools"),
    ("get", "/api/session"),
    ("put", "/api/session"),
    ("post", "/api/estop"),
    ("post", "/api/estop/reset"),
    ("get", "/api/operators"),
    ("post", "/api/operators"),
    ("get", "/api/preferences"),
    ("get", "/api/preferences/admin/gripper"),
    ("put", "/api/preferences/admin/gripper"),
    ("delete", "/api/preferences/admin/gripper"),
    ("get", "/api/corrections"),
    ("get", "/api/me"),
    ("post", "/api/logout"),
    ("get", "/api/diagnostics/loop"),
]


@pytest.fixture
def app_client(tmp_path):
    settings = Settings(data_dir=tmp_path, admin_password=ADMIN_PASSWORD)
    with TestClient(create_app(settings)) as client:
        yield client


@pytest.mark.parametrize(("method", "path"), PROTECTED)
def test_every_route_but_health_and_login_needs_a_session(app_client, method, path):
    answer = getattr(app_client, method)(path)
    assert answer.status_code == 401
    assert answer.json()["detail"] == "log in first"


def test_health_needs_no_session(app_client):
    assert app_client.get("/api/health").status_code == 200


def test_login_sets_an_httponly_strict_cookie_and_answers_a_token(app_client):
    answer = app_client.post("/api/login", json={"name": "admin", "password": ADMIN_PASSWORD})
    assert answer.status_code == 200
    assert answer.json()["role"] == "admin" and len(answer.json()["token"]) >= 40
    cookie = answer.headers["set-cookie"].lower()
    assert "lcp_session=" in cookie and "httponly" in cookie and "samesite=strict" in cookie
    assert app_client.get("/api/me").json() == {"name": "admin", "role": "admin", "in_population": True}


def test_bearer_token_works_without_the_cookie(app_client):
    token = login(app_client)
    app_client.cookies.clear()
    assert app_client.get("/api/me").status_code == 401
    assert app_client.get("/api/me", headers=bearer(token)).status_code == 200


def test_wrong_password_is_refused_and_failures_are_rate_limited(app_client):
    for _ in range(5):
        answer = app_client.post("/api/login", json={"name": "admin", "password": "nope-nope"})
        assert answer.status_code == 401
    answer = app_client.post("/api/login", json={"name": "admin", "password": ADMIN_PASSWORD})
    assert answer.status_code == 429 and int(answer.headers["retry-after"]) > 0


def test_unknown_operator_is_refused_like_a_wrong_password(app_client):
    answer = app_client.post("/api/login", json={"name": "mallory", "password": "whatever1"})
    assert answer.status_code == 401 and answer.json()["detail"] == "wrong operator name or password"


def test_logout_ends_the_token(app_client):
    token = login(app_client)
    assert app_client.post("/api/logout").status_code == 204
    assert app_client.get("/api/me", headers=bearer(token)).status_code == 401


@pytest.mark.parametrize(
    "body",
    [
        {"name": "admin"},
        {"name": "", "password": "x"},
        {"name": "admin", "password": 5},
        [],
        {"name": "a" * 65, "password": "x"},
    ],
)
def test_malformed_login_is_422(app_client, body):
    assert app_client.post("/api/login", json=body).status_code == 422


def test_first_start_without_a_password_prints_a_one_time_link(tmp_path, capsys):
    with TestClient(create_app(Settings(data_dir=tmp_path))) as client:
        service = client.app.state.service
        assert service.login_link and "/api/login/link?token=" in service.login_link
        assert service.login_link in capsys.readouterr().out
        path = service.login_link.split("8000", 1)[1]
        first = client.get(path, follow_redirects=False)
        assert first.status_code == 303 and first.headers["location"] == "/"
        assert client.get("/api/me").json()["name"] == "admin"
        client.cookies.clear()
        assert client.get(path, follow_redirects=False).status_code == 401, "used up"


def test_first_start_with_a_password_says_so_and_a_second_start_says_nothing(tmp_path, capsys):
    settings = Settings(data_dir=tmp_path, admin_password="chosen-before-the-first-start")
    with TestClient(create_app(settings)) as client:
        assert client.app.state.service.login_link is None
        assert (
            "account 'admin' was created with the password of LCP_ADMIN_PASSWORD" in capsys.readouterr().out
        )
    with TestClient(create_app(settings)):
        assert "account 'admin'" not in capsys.readouterr().out


def test_admin_creates_operators_and_operators_see_only_themselves(app_client):
    login(app_client)
    created = app_client.post("/api/operators", json={"name": "bob", "password": "bobs-password"})
    assert created.status_code == 201 and created.json() == {
        "name": "bob",
        "role": "operator",
        "in_population": True,
    }
    again = app_client.post("/api/operators", json={"name": "bob", "password": "another-one"})
    assert again.status_code == 409
    assert {o["name"] for o in app_client.get("/api/operators").json()} == {"admin", "bob"}
    login(app_client, "bob", "bobs-password")
    assert app_client.get("/api/operators").json() == [
        {"name": "bob", "role": "operator", "in_population": True}
    ]
    refused = app_client.post("/api/operators", json={"name": "eve", "password": "eves-password"})
    assert refused.status_code == 403


@pytest.mark.parametrize(
    "body",
    [
        {"name": "x y", "password": "long-enough"},
        {"name": "carol", "password": "short"},
        {"name": "carol", "password": "long-enough", "role": "root"},
        {"name": "carol", "password": "long-enough", "extra": True},
    ],
)
def test_bad_operator_bodies_are_422_and_create_nothing(app_client, body):
    login(app_client)
    assert app_client.post("/api/operators", json=body).status_code == 422
    assert [o["name"] for o in app_client.get("/api/operators").json()] == ["admin"]


def test_operators_cli_adds_lists_and_removes(tmp_path, monkeypatch, capsys):
    from app.cli import main

    monkeypatch.setenv("LCP_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("LCP_NEW_PASSWORD", "dave-password")
    assert main(["operators", "add", "dave", "--admin"]) == 0
    assert main(["operators", "list"]) == 0
    listing = capsys.readouterr().out
    assert "dave" in listing and "admin" in listing
    assert main(["operators", "remove", "dave"]) == 0
    assert main(["operators", "remove", "dave"]) == 1


def test_the_relayed_3d_scene_needs_a_session(app_client):
    assert app_client.get("/scene/").status_code == 401
    login(app_client)
    page = app_client.get("/scene/")
    assert page.status_code == 200 and "<html" in page.text.lower()


def test_the_relayed_scene_websocket_refuses_without_a_session(app_client):
    from starlette.websockets import WebSocketDisconnect

    with pytest.raises(WebSocketDisconnect) as closed, app_client.websocket_connect("/scene"):
        pass
    assert closed.value.code == 1008
