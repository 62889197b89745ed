"""A login link is a token of its own kind: single use, never a session token, and a
session token is never a link (before: any session token at /api/login/link got a
fresh cookie, so a token could renew itself forever)."""

from __future__ import annotations

import threading
from datetime import UTC, datetime, timedelta

import pytest
import sqlalchemy as sa
from fastapi.testclient import TestClient

from app.accounts.tokens import new_token, token_digest
from app.main import create_app
from app.settings import Settings
from app.store.database import downgrade, make_engine, sqlite_url, upgrade
from app.store.repository import Repository

PASSWORD = "test-admin-password"


@pytest.fixture
def repository(tmp_path) -> Repository:
    url = sqlite_url(tmp_path / "db.sqlite3")
    upgrade(url)
    repository = Repository(make_engine(url))
    repository.create_operator("ada", "hash", "admin")
    return repository


def test_a_session_token_at_the_link_route_is_refused(tmp_path):
    with TestClient(create_app(Settings(data_dir=tmp_path, admin_password=PASSWORD))) as client:
        token = client.post("/api/login", json={"name": "admin", "password": PASSWORD}).json()["token"]
        client.cookies.clear()
        answer = client.get("/api/login/link", params={"token": token}, follow_redirects=False)
        assert answer.status_code == 401
        assert "set-cookie" not in answer.headers
        assert client.get("/api/me", headers={"Authorization": f"Bearer {token}"}).status_code == 200


def test_a_link_works_once_and_is_not_a_session(repository):
    link = new_token()
    repository.create_login_link("ada", link, timedelta(hours=1))
    assert repository.session_operator(link) is None, "a link is not a session token"
    used = repository.use_login_link(link)
    assert used is not None and used.name == "ada"
    assert repository.use_login_link(link) is None, "used up"


def test_a_session_token_is_not_a_link(repository):
    token = new_token()
    repository.create_session("ada", token, timedelta(hours=1))
    assert repository.use_login_link(token) is None
    assert repository.session_operator(token).name == "ada", "and the session is untouched"


def test_an_expired_link_is_refused(repository):
    link = new_token()
    repository.create_login_link("ada", link, timedelta(seconds=-1))
    assert repository.use_login_link(link) is None


def test_two_uses_at_once_let_in_only_one(repository):
    links = [new_token() for _ in range(20)]
    for link in links:
        repository.create_login_link("ada", link, timedelta(hours=1))
    for link in links:
        results: list = []
        barrier = threading.Barrier(2)

        def use(link=link, results=results, barrier=barrier) -> None:
            barrier.wait()
            results.append(repository.use_login_link(link))

        threads = [threading.Thread(target=use) for _ in range(2)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert sum(result is not None for result in results) == 1


def test_the_migration_moves_pending_links_and_back(tmp_path):
    url = sqlite_url(tmp_path / "db.sqlite3")
    upgrade(url, "0002")
    link, session = new_token(), new_token()
    now = datetime.now(UTC)
    engine = make_engine(url)
    with engine.begin() as connection:
        connection.execute(
            sa.text(
                "INSERT INTO operators (id, name, password_hash, role, created_at) "
                "VALUES (1, 'ada', 'hash', 'admin', :now)"
            ),
            {"now": now},
        )
        for token, one_time in ((link, True), (session, False)):
            connection.execute(
                sa.text(
                    "INSERT INTO sessions (token_sha256, operator_id, created_at, expires_at, one_time) "
                    "VALUES (:digest, 1, :now, :later, :one_time)"
                ),
                {
                    "digest": token_digest(token),
                    "now": now,
                    "later": now + timedelta(hours=1),
                    "one_time": one_time,
                },
            )
    engine.dispose()
    upgrade(url)
    repository = Repository(make_engine(url))
    assert repository.session_operator(session).name == "ada"
    assert repository.session_operator(link) is None
    with repository.engine.connect() as connection:
        assert connection.execute(sa.text("SELECT count(*) FROM login_links")).scalar() == 1
    repository.engine.dispose()
    downgrade(url, "0002")
    engine = make_engine(url)
    with engine.connect() as connection:
        rows = connection.execute(
            sa.text("SELECT token_sha256, one_time FROM sessions ORDER BY one_time")
        ).all()
    engine.dispose()
    assert [(digest, bool(flag)) for digest, flag in rows] == [
        (token_digest(session), False),
        (token_digest(link), True),
    ]
    upgrade(url)
    repository = Repository(make_engine(url))
    assert repository.use_login_link(link).name == "ada", "the pending link survived both ways"
