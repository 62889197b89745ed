"""Two cells, one PostgreSQL database: an operator's corrections at either cell all stay.

Two ``learning-camera serve`` processes (each with its own control process) share one
``LCP_DATABASE_URL``, as two robot cells of one site do. The same operator teaches the
same tool at both, at different places, interleaved, with restarts in between; at the end
every committed correction is in the memory: its prediction at each taught place shows the
taught offset, the log numbers the corrections 1..revision without a gap or a double, and
no revision a cell reported committed is missing.
"""

from __future__ import annotations

from pathlib import Path

import httpx
import numpy as np
import pytest
from support.console_socket import ConsoleSocket
from support.operator_moves import Taught, arm, teach, wait_committed
from support.served_app import ServerProcess, start_server

from app.learning import MRAN

pytestmark = pytest.mark.slow  # two real servers

TOOL = "laser_vibrometer"
# Places of the work volume at least 0.4 m apart (the product preset's units do not mix
# there); P1 is where the GR starts.
P1 = np.array([1.948, 0.0, 0.98])
P2 = np.array([1.90, -0.45, 0.70])
P3 = np.array([1.90, 0.45, 0.70])
P4 = np.array([1.85, 0.0, 1.40])


def _auth(server: ServerProcess) -> dict[str, str]:
    return {"Authorization": f"Bearer {server.login()}"}


def _restart(server: ServerProcess, data: Path, url: str) -> ServerProcess:
    server.stop()
    return start_server(data, LCP_DATABASE_URL=url)


def _console(server: ServerProcess) -> ConsoleSocket:
    client = ConsoleSocket(server.ws, token=server.login())
    arm(client)
    return client


def _switch_tool(server: ServerProcess, client: ConsoleSocket, tool: str) -> None:
    """Let go of the deadman (a tool change needs a halt) and mount ``tool``."""
    client.set_input(deadman=False)
    client.wait_for(lambda s: s["mode"] == "halted")
    answer = httpx.put(f"{server.http}/api/session", json={"tool": tool}, headers=_auth(server))
    assert answer.status_code == 200, answer.text


def _log(server: ServerProcess) -> list[dict]:
    items, offset, auth = [], 0, _auth(server)
    while True:
        page = httpx.get(
            f"{server.http}/api/corrections", params={"offset": offset, "limit": 1000}, headers=auth
        ).json()
        items += page["items"]
        offset += len(page["items"])
        if offset >= page["total"]:
            return [i for i in items if i["tool"] == TOOL and i["operator"] == "admin"]


def _check_everything_is_kept(server: ServerProcess, taught: dict[str, Taught]) -> None:
    auth = _auth(server)
    exported = httpx.get(f"{server.http}/api/preferences/admin/{TOOL}", headers=auth).json()
    net = MRAN.from_state(exported["network"])
    for place, correction in taught.items():
        assert net.predict_one(correction.position) == pytest.approx(
            correction.offset, rel=0.05, abs=0.003
        ), f"the correction at {place} is gone"
    assert exported["units"] >= len(taught)
    revisions = sorted(item["memory_revision"] for item in _log(server))
    assert revisions == list(range(1, exported["revision"] + 1)), "each correction is one revision"
    assert all(c.committed_revision <= exported["revision"] for c in taught.values())
    state = httpx.get(f"{server.http}/api/state", headers=auth).json()
    assert state["memory"]["revision"] == exported["revision"]


@pytest.mark.slow
def test_interleaved_corrections_at_two_cells_are_all_kept(tmp_path: Path, postgres_url: str) -> None:
    data_a, data_b = tmp_path / "a", tmp_path / "b"
    a = start_server(data_a, LCP_DATABASE_URL=postgres_url)
    b = start_server(data_b, LCP_DATABASE_URL=postgres_url)
    taught: dict[str, Taught] = {}
    try:
        # Round 1: admin is in control at B before A teaches, so B's memory is the older one
        # when B teaches; B teaches less than A (fewer revisions).
        at_b, at_a = _console(b), _console(a)
        taught["P1"] = teach(at_a, P1, zoom=-1.0, seconds=1.5)
        taught["P2"] = teach(at_b, P2, zoom=1.0, seconds=0.8)
        assert taught["P2"].committed_revision > taught["P1"].committed_revision, (
            "B's commit came after A's: its revision is the newer one"
        )
        at_a.close()
        at_b.close()
        a, b = _restart(a, data_a, postgres_url), _restart(b, data_b, postgres_url)

        # Round 2, after the restarts: the same the other way round.
        at_b, at_a = _console(b), _console(a)
        taught["P3"] = teach(at_a, P3, zoom=-1.0, seconds=0.8)
        taught["P4"] = teach(at_b, P4, zoom=1.0, seconds=1.2)
        at_a.close()
        at_b.close()
        a, b = _restart(a, data_a, postgres_url), _restart(b, data_b, postgres_url)

        for server in (a, b):
            _check_everything_is_kept(server, taught)
    finally:
        a.stop()
        b.stop()


@pytest.mark.slow
def test_taking_control_or_switching_tools_loads_the_latest_memory(tmp_path: Path, postgres_url: str) -> None:
    a = start_server(tmp_path / "a", LCP_DATABASE_URL=postgres_url)
    b = start_server(tmp_path / "b", LCP_DATABASE_URL=postgres_url)  # running, empty memories
    try:
        at_a = _console(a)
        taught = teach(at_a, P1, zoom=-1.0, seconds=1.0)
        assert taught.offset < -0.05
        _switch_tool(a, at_a, "gripper")
        arm(at_a)
        gripper = teach(at_a, P1, zoom=1.0, seconds=0.6)
        at_a.close()

        at_b = ConsoleSocket(b.ws, token=b.login())  # takes control: loads admin's memories
        try:
            loaded = at_b.wait_for(lambda s: s["memory"]["units"] > 0, timeout=5.0)
            assert loaded["tool"] == TOOL and loaded["memory"]["revision"] == taught.committed_revision
            at_p1 = wait_committed(at_b)
            assert at_p1["zoom"]["learned_offset"] == pytest.approx(taught.offset, abs=0.003)
            _switch_tool(b, at_b, "gripper")
            switched = at_b.wait_for(
                lambda s: s["tool"] == "gripper" and s["memory"]["revision"] == gripper.committed_revision,
                timeout=5.0,
            )
            assert switched["memory"]["units"] > 0
        finally:
            at_b.close()
    finally:
        a.stop()
        b.stop()
