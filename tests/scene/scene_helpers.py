"""Helpers of the scene tests: a relay served by uvicorn."""

from __future__ import annotations

import socket
import threading

import uvicorn
from fastapi import FastAPI
from polling import wait_until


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
