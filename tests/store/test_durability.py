"""What the server reported committed survives SIGKILL, and the database stays sound."""

from __future__ import annotations

import sqlite3
import time

import httpx
import pytest
from support.console_socket import ConsoleSocket
from support.served_app import start_server

pytestmark = pytest.mark.slow  # real servers, killed

TOOL = "laser_vibrometer"


def _teach(client: ConsoleSocket, seconds: float) -> None:
    client.set_input(deadman=False)
    client.wait_for(lambda s: s["halt_reason"] == "deadman released")
    client.set_input(deadman=True, zoom=-1.0)
    time.sleep(seconds)
    client.set_input(deadman=True)


@pytest.mark.slow
def test_a_committed_correction_survives_sigkill(tmp_path):
    data = tmp_path / "data"
    server = start_server(data)
    client = ConsoleSocket(server.ws, token=server.login())
    _teach(client, 1.0)
    committed = client.wait_for(
        lambda s: s["memory"]["revision"] > 0 and s["memory"]["units"] > 0, timeout=2.0
    )
    # The episode ended (zoom back to neutral): wait for the commit that ends it.
    client.wait_for(lambda s: s["zoom"]["desired"] == s["zoom"]["commanded"], timeout=2)
    time.sleep(0.6)
    revision = client.state["memory"]["revision"]
    assert revision >= committed["memory"]["revision"]
    offset = client.state["zoom"]["learned_offset"]
    server.kill()
    client.abort()

    again = start_server(data, port=server.port)
    try:
        token = again.login()
        auth = {"Authorization": f"Bearer {token}"}
        exported = httpx.get(f"{again.http}/api/preferences/admin/{TOOL}", headers=auth).json()
        assert exported["revision"] >= revision
        log = httpx.get(f"{again.http}/api/corrections?limit=1000", headers=auth).json()
        assert log["total"] > 0 and max(i["memory_revision"] for i in log["items"]) >= revision
        state = httpx.get(f"{again.http}/api/state", headers=auth).json()
        assert state["memory"]["revision"] == exported["revision"]
        assert state["zoom"]["learned_offset"] == pytest.approx(offset, abs=1e-9)
    finally:
        again.stop()


@pytest.mark.slow
def test_kill_during_a_stream_of_corrections_loses_nothing_reported(tmp_path):
    data = tmp_path / "data"
    server = start_server(data)
    client = ConsoleSocket(server.ws, token=server.login())
    client.set_input(deadman=False)
    client.wait_for(lambda s: s["halt_reason"] == "deadman released")
    reported = 0
    start = time.monotonic()
    while time.monotonic() - start < 3.0:  # corrections back and forth, never pausing long
        phase = int((time.monotonic() - start) / 0.3) % 3
        client.set_input(deadman=True, zoom=(-1.0, 1.0, 0.0)[phase])
        time.sleep(0.02)
        reported = max(reported, client.state["memory"]["revision"])
    server.kill()  # in the middle of a correction
    client.abort()
    assert reported > 0

    database = data / "learning-camera.sqlite3"
    connection = sqlite3.connect(database)
    try:
        assert connection.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        stored = connection.execute("select max(revision) from memories").fetchone()[0]
        logged = connection.execute("select max(memory_revision) from corrections").fetchone()[0]
    finally:
        connection.close()
    assert stored >= reported and logged >= reported
