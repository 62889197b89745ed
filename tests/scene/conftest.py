"""Fixtures of the scene tests: a service (loop not started) and its scene on loopback."""

from __future__ import annotations

import os
import shutil
import socket
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import uvicorn
from fastapi import FastAPI

from app.api import scene_relay
from app.scene import CellScene
from app.service import Service
from app.settings import Settings

CHROMIUM = Path("/usr/bin/chromium")


def wait_until(condition: Callable[[], bool], timeout: float = 10.0) -> None:
    """Poll ``condition`` until it holds; fail the test after ``timeout`` seconds."""
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            pytest.fail(f"condition not met within {timeout} s")
        time.sleep(0.02)


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Service:
    """A service whose loop thread is not started: tests publish snapshots themselves."""
    folder = tmp_path_factory.mktemp("scene-service")
    return Service.build(Settings(data_dir=folder, admin_password="scene-tests-only"))


@pytest.fixture(scope="module")
def scene(service: Service) -> Iterator[CellScene]:
    """The service's scene on a free loopback port; the field redraws at once."""
    running = CellScene(service, rate_hz=30.0, field_interval=0.0)
    running.start()
    yield running
    running.stop()


class RelayServer:
    """uvicorn serving a small app with the relay router, in a thread, on loopback."""

    def __init__(self, app: FastAPI) -> None:
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            self.port = probe.getsockname()[1]
        config = uvicorn.Config(app, host="127.0.0.1", port=self.port, log_level="warning",
                                ws_max_size=65536)  # the service's default 16 × 4096 bytes
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        wait_until(lambda: self.server.started)
        self.http = f"http://127.0.0.1:{self.port}"
        self.ws = f"ws://127.0.0.1:{self.port}"

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)


@pytest.fixture(scope="module")
def relay_app(scene: CellScene) -> FastAPI:
    """An app with only the relay router and the scene in its state."""
    app = FastAPI()
    app.include_router(scene_relay.router)
    app.state.scene = scene
    return app


@pytest.fixture(scope="module")
def relay(relay_app: FastAPI) -> Iterator[RelayServer]:
    """The relay app served by uvicorn on a free loopback port."""
    server = RelayServer(relay_app)
    yield server
    server.stop()


@pytest.fixture
def chromium() -> Path:
    """Debian's Chromium; skips without it, except under CI=true where it must exist."""
    if not CHROMIUM.exists() or shutil.which(str(CHROMIUM)) is None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"{CHROMIUM} is missing and CI=true: install the chromium package")
        pytest.skip(f"browser test: {CHROMIUM} not found (apt-get install chromium)")
    return CHROMIUM
