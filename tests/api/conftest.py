"""A real service on a free loopback port, started as the README starts it."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from support.served_app import ServerProcess, start_server


@pytest.fixture
def server(tmp_path) -> Iterator[ServerProcess]:
    """A fresh service (its own data folder) for one test."""
    running = start_server(tmp_path / "data")
    yield running
    running.stop()
