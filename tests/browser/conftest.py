"""Headless Debian Chromium driven by Playwright, against a real server on loopback."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from support.browser_setup import CHROMIUM_ARGS, chromium_or_skip
from support.served_app import ServerProcess, start_server


@pytest.fixture(scope="module")
def browser():
    executable = chromium_or_skip()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:  # each launch gets a fresh, empty profile
        launched = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        yield launched
        launched.close()


@pytest.fixture
def live_server(tmp_path) -> Iterator[ServerProcess]:
    server = start_server(tmp_path / "data")
    yield server
    server.stop()
