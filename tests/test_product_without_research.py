"""The service without the research extras: ``pip install learning-camera`` (no ``[research]``)
serves the console, and ``bench`` / ``experiment`` say what to install instead of a traceback.

The research packages are hidden from a child interpreter by an import hook, as if they were
not installed (this test environment has them, for the rest of the suite).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from support.served_app import ADMIN_PASSWORD, free_port

from app.cli import RESEARCH_PACKAGES

pytestmark = pytest.mark.slow

#: Run first in the child: any import of a research package fails as a missing one does.
HIDE_RESEARCH = f"""
import sys
HIDDEN = {sorted(RESEARCH_PACKAGES)!r}
class _NotInstalled:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in HIDDEN:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None
sys.meta_path.insert(0, _NotInstalled())
from app.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _without_research(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", HIDE_RESEARCH, *args], **kwargs)


def test_the_service_serves_the_console_without_the_research_packages(tmp_path: Path) -> None:
    port = free_port()
    environment = {**os.environ, "LCP_DATA_DIR": str(tmp_path / "data"), "LCP_ADMIN_PASSWORD": ADMIN_PASSWORD}
    log = tmp_path / "server.log"
    with open(log, "w") as out:
        server = _without_research(
            "serve",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            env=environment,
            stdout=out,
            stderr=subprocess.STDOUT,
        )
    try:
        deadline = time.monotonic() + 120.0
        health = None
        while time.monotonic() < deadline and server.poll() is None:
            try:
                health = httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1)
                break
            except httpx.HTTPError:
                time.sleep(0.2)
        assert health is not None and health.status_code == 200, log.read_text()
        assert httpx.get(f"http://127.0.0.1:{port}/", timeout=5).status_code == 200
        login = httpx.post(
            f"http://127.0.0.1:{port}/api/login", json={"name": "admin", "password": ADMIN_PASSWORD}
        )
        assert login.status_code == 200
        token = login.json()["token"]
        state = httpx.get(f"http://127.0.0.1:{port}/api/state", headers={"Authorization": f"Bearer {token}"})
        assert state.status_code == 200 and state.json()["mode"] in ("halted", "running")
    finally:
        server.terminate()
        server.wait(timeout=20)
    text = log.read_text()
    assert "ModuleNotFoundError" not in text and "Traceback" not in text


@pytest.mark.parametrize(("command", "target"), [("experiment", "operators"), ("bench", "mran")])
def test_the_research_commands_say_what_to_install(command: str, target: str) -> None:
    done = _without_research(command, target, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = done.communicate(timeout=120)
    assert done.returncode == 2, err
    assert f"learning-camera {command} needs the research extras" in out
    assert "pip install 'learning-camera[research]'" in out and "Traceback" not in err
