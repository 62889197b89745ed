"""``learning-camera serve`` as a separate process on a free loopback port, as a user starts
it: for the benches, and (through ``tests/support/served_app.py``) the end-to-end tests."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import httpx

#: The first admin's password for servers started here.
ADMIN_PASSWORD = "bench-admin-password"
START_TIMEOUT_S = 60.0  # [s] for the server to answer /api/health


def free_port() -> int:
    """A loopback port nothing listens on right now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@dataclass
class ServerProcess:
    """A running ``python -m app serve``: its process, port, log file (stdout and stderr)
    and the first admin's password."""

    process: subprocess.Popen
    port: int
    log_path: Path
    admin_password: str = ADMIN_PASSWORD

    @property
    def http(self) -> str:
        """Base URL of the REST API."""
        return f"http://127.0.0.1:{self.port}"

    @property
    def ws(self) -> str:
        """URL of the console websocket."""
        return f"ws://127.0.0.1:{self.port}/ws"

    def login(self, name: str = "admin", password: str | None = None) -> str:
        """A session token of ``name`` (None: the first admin's password)."""
        answer = httpx.post(
            f"{self.http}/api/login", json={"name": name, "password": password or self.admin_password}
        )
        answer.raise_for_status()
        return answer.json()["token"]

    def stop(self) -> None:
        """Shut down as an operator would (SIGTERM); SIGKILL if it is not gone in 10 s."""
        self.process.terminate()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.kill()

    def stop_group(self) -> None:
        """SIGTERM to the whole process group, as `timeout`, systemd or Ctrl+C (SIGINT) send
        it (the server must have been started with ``own_group``)."""
        os.killpg(self.process.pid, signal.SIGTERM)
        try:
            self.process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.kill()

    def kill(self) -> None:
        """A crash: SIGKILL at once."""
        self.process.kill()
        self.process.wait()


def start_server(
    data_dir: Path,
    *,
    port: int | None = None,
    timeout: float = START_TIMEOUT_S,
    own_group: bool = False,
    admin_password: str = ADMIN_PASSWORD,
    environment: Mapping[str, str] | None = None,
    **env: str,
) -> ServerProcess:
    """Serve with ``LCP_DATA_DIR=data_dir`` and the settings of ``environment`` and ``env``;
    returns once it answers. ``own_group``: in a process group of its own, as systemd or a
    terminal runs it (see :meth:`ServerProcess.stop_group`)."""
    port = port or free_port()
    data_dir.mkdir(parents=True, exist_ok=True)
    log_path = data_dir / f"server-{port}.log"
    settings = {**(environment or {}), **env}
    variables = {
        **os.environ,
        "LCP_DATA_DIR": str(data_dir),
        "LCP_ADMIN_PASSWORD": admin_password,
        **settings,
    }
    with open(log_path, "w") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "app", "serve", "--host", "127.0.0.1", "--port", str(port)],
            env=variables,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=own_group,
        )
    server = ServerProcess(process, port, log_path, admin_password)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"the server exited:\n{log_path.read_text()}")
        try:
            if httpx.get(f"{server.http}/api/health", timeout=1).status_code == 200:
                return server
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    server.kill()
    raise RuntimeError(f"the server did not answer within {timeout:.0f} s:\n{log_path.read_text()}")
