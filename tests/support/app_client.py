"""The one way the API tests get an app: a test client of a fresh app on a data folder of
its own, the first admin known, the lifespan run (the service started) while it is open."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from support.auth_helpers import ADMIN_PASSWORD, bearer, login


def app_client(
    data_dir: Path, *, logged_in: Literal["cookie", "bearer"] | None = None, **settings: Any
) -> TestClient:
    """A test client of the app on ``data_dir`` with ``settings``; use it in a ``with``.

    ``logged_in``: as the first admin once it is entered, by the session cookie or by an
    ``Authorization`` header on every request; None: not logged in.
    """
    client = _LoggingInClient(
        create_app(Settings(data_dir=data_dir, admin_password=ADMIN_PASSWORD, **settings))
    )
    client.log_in_as = logged_in
    return client


class _LoggingInClient(TestClient):
    """A TestClient that logs in as the first admin when entered (after the lifespan starts)."""

    log_in_as: Literal["cookie", "bearer"] | None = None

    def __enter__(self) -> _LoggingInClient:
        super().__enter__()
        if self.log_in_as is not None:
            token = login(self)
            if self.log_in_as == "bearer":
                self.headers.update(bearer(token))
        return self
