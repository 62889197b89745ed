"""Both engines: each store test runs on a temporary SQLite file and on a real PostgreSQL."""

from __future__ import annotations

import pytest

from app.store.database import sqlite_url


@pytest.fixture(params=["sqlite", "postgresql"])
def url(request, tmp_path) -> str:
    """An empty database of either engine."""
    if request.param == "sqlite":
        return sqlite_url(tmp_path / "db.sqlite3")
    return request.getfixturevalue("postgres_url")
