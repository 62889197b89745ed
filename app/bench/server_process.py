"""Start and stop ``learning-camera serve`` as a separate process on a free loopback port
(for ``bench service``)."""

from __future__ import annotations

import os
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


def free_port() -> int:
    """A loopback port nothing listens on right now."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@dataclass
class ServerProcess:
    """A running ``python -m app serve``."""

    process: subprocess.Popen
    port: int
    log_path: Path

    @property
    def http(self) -> str:
        """Base URL of the REST API."""
        return f"http://127.0.0.1:{self.port}"

    @property
    def ws(self) -> str:
        """URL of the websocket."""
        return f"ws://127.0.0.1:{self.port}/ws"

    def login(self, name: str = "admin", password: str | None = None) -> str:
        """A session token of ``name`` (the admin's password defaults to ``ADMIN_PASSWORD``)."""
        answer = httpx.post(
            self.http + "/api/login", json={"name": name, "password": password or ADMIN_PASSWORD}
        )
        answer.raise_for_status()
        return answer.json()["token"]

    def stop(self) -> None:
        """SIGTERM, then SIGKILL after 10 s."""
        self.process.terminate()
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


def start_server(
    data_dir: Path,
    *,
    port: int | None = None,
    timeout: float = 60.0,
    environment: Mapping[str, str] | None = None,
    **env: str,
) -> ServerProcess:
    """Start the service with ``LCP_DATA_DIR=data_dir`` (and the settings of ``environment``
    and ``env``); wait until it answers."""
    env = {**(environment or {}), **env}
    port = port or free_port()
    data_dir.mkdir(parents=True, exist_ok=True)
    log_path = data_dir / f"server-{port}.log"
    environment = {**os.environ, "LCP_DATA_DIR": str(data_dir), "LCP_ADMIN_PASSWORD": ADMIN_PASSWORD, **env}
    with open(log_path, "w") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "app", "serve", "--host", "127.0.0.1", "--port", str(port)],
            env=environment,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"server exited:\n{log_path.read_text()}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/api/health", timeout=1).status_code == 200:
                return ServerProcess(process, port, log_path)
        except httpx.HTTPError:
            time.sleep(0.2)
    process.kill()
    raise RuntimeError(f"server did not answer within {timeout:.0f} s:\n{log_path.read_text()}")
