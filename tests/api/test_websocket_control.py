"""The console service over a real uvicorn server: teaching, safety and refusals."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from support.console_socket import ConsoleSocket
from support.operator_moves import arm, drive_to, teach

pytestmark = pytest.mark.slow  # real servers

GOAL_B = np.array([2.02, -0.30, 0.80])  # location B of robots/cell.toml


def _drive_to(client: ConsoleSocket, goal: np.ndarray, timeout: float = 20.0) -> dict:
    """Steer the GR tool to ``goal``; a halt on the way fails the test, but for those a
    loaded test machine rightly causes (late input, a starved loop: re-armed)."""
    return drive_to(client, goal, timeout, rearm="starved")


def _wait_settled(client: ConsoleSocket, tolerance: float = 0.003) -> dict:
    return client.wait_for(
        lambda s: abs(s["zoom"]["actual"] - s["zoom"]["commanded"]) < tolerance, timeout=15
    )


@pytest.mark.slow
def test_teaching_a_zoom_offset_and_finding_it_again(server):
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        arm(client)
        _drive_to(client, GOAL_B)
        _wait_settled(client)
        # Closer, at full deflection; a halt but for a loaded machine's fails the test.
        teach(client, GOAL_B, zoom=-1.0, seconds=1.5, rearm="starved", timeout=20.0)
        taught = _wait_settled(client)
        offset = taught["zoom"]["learned_offset"]
        assert offset < -0.05, f"the memory learned {offset:.3f} m"
        assert taught["memory"]["units"] >= 1 and taught["memory"]["revision"] > 0
        assert taught["zoom"]["commanded"] == pytest.approx(1.0 + offset, abs=1e-6)
        assert taught["zoom"]["actual"] == pytest.approx(taught["zoom"]["commanded"], abs=0.003)

        _drive_to(client, GOAL_B + np.array([-0.15, 0.45, 0.45]))  # far away: nominal zoom
        away = _wait_settled(client)
        assert abs(away["zoom"]["learned_offset"]) < 0.1 * abs(offset)
        back = _drive_to(client, GOAL_B)
        assert back["zoom"]["learned_offset"] == pytest.approx(offset, abs=0.01 * abs(offset))
    finally:
        client.close()


def test_stale_input_halts_and_stops_learning(server):
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        arm(client)
        client.set_input(deadman=True, zoom=-1.0)
        client.wait_for(lambda s: s["memory"]["revision"] > 0)
        client.streaming = False  # the operator's input stops arriving
        held = client.wait_for(lambda s: s["mode"] == "halted", timeout=2)
        assert held["holding"] and held["halt_reason"].startswith("input late: holding")
        assert held["input_age_ms"] >= 100 and held["holds"] >= 1
        # Past the resume window (500 ms) the hold is a halt that needs the re-press.
        halted = client.wait_for(lambda s: not s["holding"], timeout=2)
        assert halted["mode"] == "halted" and "older than 100 ms" in halted["halt_reason"]
        assert halted["input_age_ms"] >= 600
        time.sleep(0.7)  # the correction that was under way is committed within 0.5 s
        settled = client.state
        time.sleep(0.5)
        later = client.state
        assert later["memory"]["revision"] == settled["memory"]["revision"], "no learning halted"
        assert later["zoom"]["learned_offset"] == settled["zoom"]["learned_offset"]
        assert later["gr"]["q"] == pytest.approx(halted["gr"]["q"], abs=1e-3)
    finally:
        client.close()


def test_releasing_the_deadman_halts_at_once(server):
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        arm(client)
        client.set_input(deadman=True, y=1.0)
        client.wait_for(lambda s: s["mode"] == "running")
        client.set_input(deadman=False, y=1.0)
        seq = client.send_input_now()
        halted = client.wait_for(lambda s: s["seq_ack"] >= seq)
        assert halted["mode"] == "halted" and halted["halt_reason"] == "deadman released"
        time.sleep(0.3)  # the halt ramp (0.1 s) is over: nothing moves any more
        first = client.state["gr"]["q"]
        time.sleep(0.3)
        assert client.state["gr"]["q"] == pytest.approx(first, abs=1e-9)
    finally:
        client.close()


def test_estop_latches_until_reset(server):
    import httpx

    client = ConsoleSocket(server.ws, token=server.login())
    try:
        arm(client)
        client.send_raw(json.dumps({"type": "estop"}))
        stopped = client.wait_for(lambda s: s["mode"] == "estop")
        assert "e-stop" in stopped["halt_reason"]
        client.set_input(deadman=False)
        time.sleep(0.1)
        client.set_input(deadman=True, y=1.0)
        time.sleep(0.5)
        assert client.state["mode"] == "estop", "the latch holds while input goes on"
        auth = {"Authorization": f"Bearer {server.login()}"}
        assert httpx.post(server.http + "/api/estop/reset", headers=auth).status_code == 200
        after = client.wait_for(lambda s: s["mode"] != "estop")
        assert after["mode"] == "halted", "a reset does not restart motion by itself"
        arm(client)
        assert httpx.post(server.http + "/api/estop", headers=auth).json()["mode"] == "estop"
        client.wait_for(lambda s: s["mode"] == "estop")
    finally:
        client.close()


def test_connection_dropped_without_close_frame_halts(server):
    import httpx

    token = server.login()
    client = ConsoleSocket(server.ws, token=token)
    arm(client)
    client.set_input(deadman=True, y=1.0)
    time.sleep(0.2)
    client.abort()
    deadline = time.monotonic() + 2.0
    while time.monotonic() < deadline:
        state = httpx.get(server.http + "/api/state", headers={"Authorization": f"Bearer {token}"}).json()
        if state["mode"] == "halted":
            break
        time.sleep(0.02)
    assert state["mode"] == "halted", state["halt_reason"]


BAD_MESSAGES = {
    "nan": '{"type":"input","seq":5,"axes":{"x":NaN,"y":0,"z":0,"yaw":0,"zoom":0},"deadman":true}',
    "huge": '{"type":"input","seq":5,"axes":{"x":1e400,"y":0,"z":0,"yaw":0,"zoom":0},"deadman":true}',
    "range": '{"type":"input","seq":5,"axes":{"x":1.5,"y":0,"z":0,"yaw":0,"zoom":0},"deadman":true}',
    "shape": '{"type":"input","seq":5,"axes":[0,0,0],"deadman":true}',
    "unknown": '{"type":"teleport","seq":5}',
    "not json": "hello",
    "oversize": json.dumps({"type": "estop", "pad": "x" * 5000}),
}


def test_bad_messages_are_refused_and_move_nothing(server):
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        arm(client)
        client.streaming = False
        client.set_input(deadman=True)
        for _ in range(5):
            client.send_input_now()
            time.sleep(0.02)
        before = client.state
        for name, text in BAD_MESSAGES.items():
            client.send_raw(text)
            error = client.wait_error()
            assert error["message"], name
            client.send_input_now()  # keep the input fresh between the refusals
        assert "finite" in client.errors[0]["message"]
        assert "exceeds" in client.errors[-1]["message"]
        time.sleep(0.1)
        after = client.state
        assert after["mode"] == "running", "refusals do not halt a valid session"
        assert after["gr"]["q"] == pytest.approx(before["gr"]["q"], abs=1e-9)
        assert after["memory"]["revision"] == before["memory"]["revision"]
    finally:
        client.close()


def test_repeated_bad_messages_close_with_policy_violation(server):
    client = ConsoleSocket(server.ws, token=server.login(), stream=False)
    for _ in range(12):
        try:
            client.send_raw("garbage")
        except Exception:
            break
        time.sleep(0.01)
    deadline = time.monotonic() + 5
    while client.closed is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert client.closed is not None and client.closed[0] == 1008


def test_second_connection_observes_and_cannot_move_the_robots(server):
    first = ConsoleSocket(server.ws, token=server.login())
    second = ConsoleSocket(server.ws, token=server.login())
    try:
        arm(first)
        assert first.state["controller"] is True
        observed = second.wait_for(lambda s: s["observers"] == 1)
        assert observed["controller"] is False
        first.set_input(deadman=True)  # hold still
        time.sleep(0.2)
        before = first.state["gr"]["q"]
        second.set_input(deadman=True, x=1.0, zoom=-1.0)
        error = second.wait_error()
        assert "observes" in error["message"]
        time.sleep(0.3)
        assert first.state["gr"]["q"] == pytest.approx(before, abs=1e-9)
    finally:
        first.close()
        second.close()
