"""The one query that re-checks every open console's session: known, unexpired sessions
come back with their operator; unknown, expired and logged-out ones do not."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import timedelta

import pytest

from app.store.database import make_engine, upgrade
from app.store.repository import Repository
from app.store.token_digest import token_digest


@pytest.fixture
def repository(url: str) -> Iterator[Repository]:
    """A migrated database with the operators ``ada`` and ``bob``."""
    upgrade(url)
    engine = make_engine(url)
    store = Repository(engine)
    store.create_operator("ada", "hash", "operator")
    store.create_operator("bob", "hash", "operator")
    yield store
    engine.dispose()


def test_live_sessions_names_the_operator_of_each_valid_session(repository: Repository) -> None:
    repository.create_session("ada", "ada-token", timedelta(hours=1))
    repository.create_session("bob", "bob-token", timedelta(hours=1))
    repository.create_session("bob", "expired-token", timedelta(seconds=-1))
    repository.create_session("ada", "logged-out-token", timedelta(hours=1))
    repository.end_session("logged-out-token")
    asked = [token_digest(t) for t in ("ada-token", "bob-token", "expired-token", "logged-out-token")]
    asked.append(token_digest("never-issued"))
    assert repository.live_sessions(asked) == {
        token_digest("ada-token"): "ada",
        token_digest("bob-token"): "bob",
    }


def test_live_sessions_of_nothing_asks_nothing(repository: Repository) -> None:
    assert repository.live_sessions([]) == {}


def test_live_sessions_answers_for_hundreds_of_consoles_at_once(repository: Repository) -> None:
    tokens = [f"token-{i}" for i in range(300)]
    for token in tokens:
        repository.create_session("ada", token, timedelta(hours=1))
    live = repository.live_sessions(token_digest(t) for t in tokens)
    assert len(live) == 300 and set(live.values()) == {"ada"}
