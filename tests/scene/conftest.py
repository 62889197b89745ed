"""Fixtures of the scene tests: a service (loop not started) and its scene on loopback."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from support.scene_helpers import RelayServer

from app.api import scene_relay
from app.scene import CellScene
from app.service import Service
from app.settings import Settings

CHROMIUM = Path("/usr/bin/chromium")
STATIC_DIR = Path(__file__).resolve().parents[2] / "static"


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Service:
    """A service whose loop thread is not started: tests publish snapshots themselves.

    Its control core is in this process (the scene reads the same faces of it as of the
    control process's proxies), so that tests can set the snapshots and memories the
    scene must draw; the browser tests drive a real server with the control process.
    """
    folder = tmp_path_factory.mktemp("scene-service")
    settings = Settings(data_dir=folder, admin_password="scene-tests-only", control_process=False)
    return Service.build(settings)


@pytest.fixture(scope="module")
def scene(service: Service) -> Iterator[CellScene]:
    """The service's scene on a free loopback port; the field redraws at once."""
    running = CellScene(service, rate_hz=30.0, field_interval=0.0)
    running.start()
    yield running
    running.stop()


@pytest.fixture(scope="module")
def relay_app(scene: CellScene) -> FastAPI:
    """An app with only the relay router and the scene in its state.

    The session check is the service's (tests/api and tests/browser cover it); here
    everyone may pass, to test the relaying itself.
    """
    app = FastAPI()
    app.include_router(scene_relay.router)
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")  # scene-frame.js
    app.dependency_overrides[scene_relay.scene_access] = _allow_all
    app.state.scene = scene
    return app


async def _allow_all() -> scene_relay.SceneAccess:
    return scene_relay.SceneAccess("tester", True, None)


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
