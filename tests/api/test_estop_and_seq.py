"""Who may reset an e-stop (the operator in control, or an admin), the state naming who
latched and who reset it; and input with an old ``seq`` is refused and moves nothing."""

from __future__ import annotations

import json
import time
from collections.abc import Iterator

import httpx
import pytest
from support.console_socket import ConsoleSocket
from support.served_app import ServerProcess, start_server

pytestmark = pytest.mark.slow  # a real server


@pytest.fixture(scope="module")
def cell(tmp_path_factory) -> Iterator[ServerProcess]:
    running = start_server(tmp_path_factory.mktemp("estop") / "data")
    admin = {"Authorization": f"Bearer {running.login()}"}
    for name in ("bob", "carol"):
        created = httpx.post(
            running.http + "/api/operators",
            headers=admin,
            json={"name": name, "password": f"{name}s-password"},
        )
        assert created.status_code == 201
    yield running
    running.stop()


def _auth(server: ServerProcess, name: str) -> dict[str, str]:
    password = None if name == "admin" else f"{name}s-password"
    return {"Authorization": f"Bearer {server.login(name, password)}"}


def _reset(server: ServerProcess, name: str) -> httpx.Response:
    return httpx.post(server.http + "/api/estop/reset", headers=_auth(server, name))


def test_only_the_operator_in_control_or_an_admin_resets_the_estop(cell):
    bob = ConsoleSocket(cell.ws, token=cell.login("bob", "bobs-password"))
    carol = ConsoleSocket(cell.ws, token=cell.login("carol", "carols-password"))
    try:
        assert bob.wait_for(lambda s: s["controller"])["controller_name"] == "bob"
        carol.wait_for(lambda s: not s["controller"])
        carol.send_raw(json.dumps({"type": "estop"}))  # anyone may stop
        latched = bob.wait_for(lambda s: s["mode"] == "estop")
        assert latched["estop_by"] == "carol" and latched["estop_reset_by"] is None

        refused = _reset(cell, "carol")
        assert refused.status_code == 403 and "bob" in refused.json()["detail"]
        time.sleep(0.2)
        assert bob.state["mode"] == "estop", "the refused reset changed nothing"

        answer = _reset(cell, "bob")
        assert answer.status_code == 200 and answer.json()["by"] == "bob"
        after = bob.wait_for(lambda s: s["mode"] != "estop")
        assert after["estop_by"] == "carol" and after["estop_reset_by"] == "bob"

        stopped = httpx.post(cell.http + "/api/estop", headers=_auth(cell, "bob"))
        assert stopped.json()["by"] == "bob"
        again = carol.wait_for(lambda s: s["mode"] == "estop")
        assert again["estop_by"] == "bob" and again["estop_reset_by"] is None
    finally:
        bob.close()
        carol.close()
    # Nobody in control now: only an admin may reset.
    assert _reset(cell, "bob").status_code == 403
    answer = _reset(cell, "admin")
    assert answer.status_code == 200
    state = httpx.get(cell.http + "/api/state", headers=_auth(cell, "admin")).json()
    assert state["mode"] != "estop" and state["estop_reset_by"] == "admin"


def _input(seq: int, deadman: bool = True, **axes: float) -> str:
    return json.dumps(
        {
            "type": "input",
            "seq": seq,
            "deadman": deadman,
            "axes": {"x": 0.0, "y": 0.0, "z": 0.0, "yaw": 0.0, "zoom": 0.0, **axes},
        }
    )


def test_input_with_an_old_seq_is_refused_and_moves_nothing(cell):
    client = ConsoleSocket(cell.ws, token=cell.login(), stream=False)
    try:
        client.wait_for(lambda s: s["controller"])
        seq = 1000
        for deadman in (False, True, True, True):
            seq += 1
            client.send_raw(_input(seq, deadman))
            time.sleep(0.02)
        client.wait_for(lambda s: s["mode"] == "running")
        before = client.state["gr"]["q"]
        for _ in range(40):  # 0.8 s of fresh, still input, each followed by a replayed jog
            seq += 1
            client.send_raw(_input(seq))
            client.send_raw(_input(seq - 1, y=1.0))  # an old seq
            client.send_raw(_input(7, y=-1.0))  # a much older one
            time.sleep(0.02)
        seq += 1
        client.send_raw(_input(seq))
        last = client.wait_for(lambda s: s["seq_ack"] == seq)
        assert last["mode"] == "running", "the refusals did not halt a valid session"
        assert last["gr"]["q"] == pytest.approx(before, abs=1e-9), "a replayed input moved the GR"
        assert client.errors and "not newer" in client.errors[0]["message"]
        assert len(client.errors) == 80
        assert all(ack_seq > 1000 and ack_seq != 7 for ack_seq in client.acks)
        assert client.closed is None
    finally:
        client.close()
