"""The service as ``python -m app serve`` in a process of its own on loopback, for the
end-to-end tests: the benches' :mod:`app.bench.server_process`, with the tests' admin.

End-to-end tests run the real server (uvicorn, the control process, a SQLite file in a
temporary folder) and talk to it over HTTP and the websocket.
"""

from __future__ import annotations

from pathlib import Path

from app.bench.server_process import ServerProcess, free_port
from app.bench.server_process import start_server as _start_server

__all__ = ["ADMIN_PASSWORD", "ServerProcess", "free_port", "start_server"]

ADMIN_PASSWORD = "tests-admin-password"  # the first admin's, for every server started here


def start_server(
    data_dir: Path, *, port: int | None = None, own_group: bool = False, **env: str
) -> ServerProcess:
    """Serve with ``LCP_DATA_DIR=data_dir`` and the settings ``env`` (see
    :func:`app.bench.server_process.start_server`); returns once it answers."""
    return _start_server(data_dir, port=port, own_group=own_group, admin_password=ADMIN_PASSWORD, **env)
