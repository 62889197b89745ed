"""A real PostgreSQL server for the tests, and a fresh database on it for each test.

Where ``LCP_TEST_POSTGRES_URL`` is set (``.ci/run`` sets it), that server is used: the URL
names a role that may create databases. Otherwise a throwaway server is started here:
``initdb`` and ``pg_ctl`` of the installed PostgreSQL under a temporary folder, on a free
loopback port, run as the ``postgres`` user when the tests run as root (PostgreSQL refuses
to run as root), and stopped at the end of the session. Where neither works the tests
that need it skip, saying why, except in CI (``CI=true``), where they fail.
"""

from __future__ import annotations

import glob
import os
import pwd
import secrets
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import sqlalchemy as sa
from sqlalchemy.engine import make_url

URL_VARIABLE = "LCP_TEST_POSTGRES_URL"
START_TIMEOUT = 60.0  # [s]


class PostgresUnavailableError(RuntimeError):
    """No PostgreSQL server could be found or started (the reason is the message)."""


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _binary(name: str) -> str:
    """``name`` from PATH or from Debian's /usr/lib/postgresql/<version>/bin (newest)."""
    found = shutil.which(name)
    if found:
        return found
    candidates = sorted(
        glob.glob(f"/usr/lib/postgresql/*/bin/{name}"),
        key=lambda path: int(Path(path).parts[-3]) if Path(path).parts[-3].isdigit() else 0,
    )
    if not candidates:
        raise PostgresUnavailableError(
            f"PostgreSQL's {name} is not installed (Debian: apt-get install postgresql)"
        )
    return candidates[-1]


@dataclass
class ThrowawayServer:
    """A PostgreSQL cluster in a temporary folder, listening on 127.0.0.1 only."""

    folder: Path
    port: int
    as_user: str | None  # run the binaries as this user (when we are root)

    @property
    def url(self) -> str:
        """The superuser's URL (trust authentication on loopback)."""
        return f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/postgres"

    def _run(self, *command: str) -> subprocess.CompletedProcess:
        prefix = ["runuser", "-u", self.as_user, "--"] if self.as_user else []
        return subprocess.run(
            [*prefix, *command], capture_output=True, text=True, timeout=START_TIMEOUT, check=False
        )

    def start(self) -> None:
        """initdb, then pg_ctl start (waits until it accepts connections)."""
        data = self.folder / "data"
        done = self._run(
            _binary("initdb"), "-D", str(data), "-U", "postgres", "--auth=trust", "--no-sync", "-E", "UTF8"
        )
        if done.returncode != 0:
            raise PostgresUnavailableError(f"initdb failed: {done.stderr.strip() or done.stdout.strip()}")
        options = (
            f"-p {self.port} -c listen_addresses=127.0.0.1 -k {self.folder} "
            "-c fsync=off -c max_connections=100"
        )
        done = self._run(
            _binary("pg_ctl"),
            "-D",
            str(data),
            "-l",
            str(self.folder / "server.log"),
            "-o",
            options,
            "-w",
            "-t",
            str(int(START_TIMEOUT)),
            "start",
        )
        if done.returncode != 0:
            log = (self.folder / "server.log").read_text() if (self.folder / "server.log").exists() else ""
            raise PostgresUnavailableError(f"pg_ctl start failed: {done.stderr.strip()} {log[-2000:]}")

    def stop(self) -> None:
        """Stop the server and delete its folder."""
        self._run(_binary("pg_ctl"), "-D", str(self.folder / "data"), "-m", "fast", "-w", "stop")
        shutil.rmtree(self.folder, ignore_errors=True)


def start_throwaway_server() -> ThrowawayServer:
    """Start a throwaway server; raises :class:`PostgresUnavailableError` with the reason."""
    as_user = None
    if os.geteuid() == 0:
        try:
            pwd.getpwnam("postgres")
        except KeyError:
            raise PostgresUnavailableError(
                "running as root and there is no 'postgres' user to run the server as"
            ) from None
        if shutil.which("runuser") is None:
            raise PostgresUnavailableError("running as root and runuser is missing")
        as_user = "postgres"
    folder = Path(tempfile.mkdtemp(prefix="lcp-postgres-"))
    if as_user:
        record = pwd.getpwnam(as_user)
        os.chown(folder, record.pw_uid, record.pw_gid)
    server = ThrowawayServer(folder, _free_port(), as_user)
    try:
        server.start()
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    return server


def wait_for_server(url: str, timeout: float = START_TIMEOUT) -> None:
    """Wait until ``url`` accepts connections."""
    engine = sa.create_engine(url, poolclass=sa.pool.NullPool)
    deadline = time.monotonic() + timeout
    try:
        while True:
            try:
                with engine.connect():
                    return
            except sa.exc.OperationalError as error:
                if time.monotonic() > deadline:
                    raise PostgresUnavailableError(f"no PostgreSQL at {url}: {error}") from None
                time.sleep(0.2)
    finally:
        engine.dispose()


@contextmanager
def postgres_server() -> Iterator[str]:
    """The URL of a server where databases may be created (the given one, or a throwaway)."""
    given = os.environ.get(URL_VARIABLE)
    if given:
        wait_for_server(given)
        yield given
        return
    server = start_throwaway_server()
    try:
        wait_for_server(server.url)
        yield server.url
    finally:
        server.stop()


@contextmanager
def fresh_database(server_url: str) -> Iterator[str]:
    """A new, empty database on the server (dropped afterwards); yields its URL."""
    name = f"lcp_test_{secrets.token_hex(6)}"
    admin = sa.create_engine(server_url, isolation_level="AUTOCOMMIT", poolclass=sa.pool.NullPool)
    try:
        with admin.connect() as connection:
            connection.execute(sa.text(f'CREATE DATABASE "{name}"'))
        try:
            yield make_url(server_url).set(database=name).render_as_string(hide_password=False)
        finally:
            _drop(admin, name)
    finally:
        admin.dispose()


def _drop(admin: sa.Engine, name: str, attempts: int = 50) -> None:
    """Drop the database; a backend of another role connected to it (an autovacuum worker
    of the server's own) cannot be terminated by FORCE, so wait for it to leave."""
    for attempt in range(attempts):
        try:
            with admin.connect() as connection:
                connection.execute(sa.text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
            return
        except sa.exc.ProgrammingError as error:
            if "pg_signal_backend" not in str(error) or attempt == attempts - 1:
                raise
            time.sleep(0.1)
