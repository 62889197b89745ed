"""The viewpoint over the websocket: the optional axes, the state's ``viewpoint``, learning."""

from __future__ import annotations

import json
import time

import pytest
from support.console_socket import ConsoleSocket
from support.operator_moves import arm

pytestmark = pytest.mark.slow  # real servers


def _hold(client: ConsoleSocket, done, timeout: float = 30.0, **axes: float) -> dict:
    """Hold ``axes`` until ``done(state)``; re-arms after a halt (a loaded machine may
    deliver input late, and the loop halts: that is the safety, not the viewpoint)."""
    deadline = time.monotonic() + timeout
    client.set_input(deadman=True, **axes)
    while time.monotonic() < deadline:
        state = client.state
        if done(state):
            return state
        if state["mode"] == "halted":
            arm(client)
            client.set_input(deadman=True, **axes)
        time.sleep(0.02)
    raise AssertionError(f"not reached in {timeout} s; last: {client.state}")


def test_viewpoint_axes_teach_the_viewpoint_and_the_state_shows_it(server):
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        arm(client)
        first = client.wait_for(lambda s: s["mode"] == "running", timeout=10)
        view = first["viewpoint"]
        assert view["learned"] == [0.0, 0.0] and view["commanded"] == [0.0, 0.0]
        assert view["applied"] == [0.0, 0.0] and view["limits"] == pytest.approx([60.0, 30.0])
        taught = _hold(
            client,
            lambda s: s["viewpoint"]["learned"][0] > 3.0 and s["viewpoint"]["learned"][1] < -3.0,
            view_azimuth=1.0,
            view_elevation=-1.0,
        )
        assert taught["memory"]["units"] >= 2, "one unit per angle network"
        turned = _hold(
            client,
            lambda s: (
                s["mode"] == "running"
                and abs(s["viewpoint"]["applied"][0] - s["viewpoint"]["commanded"][0]) < 0.5
                and s["viewpoint"]["commanded"][0] > 3.0
            ),
        )
        assert turned["viewpoint"]["applied"][1] < -2.0, "the camera turned down as taught"
        assert turned["pointing_error_deg"] < 2.0
    finally:
        client.close()


def test_an_input_without_the_viewpoint_axes_is_accepted_and_a_bad_one_refused(server):
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        arm(client)
        client.streaming = False
        seq = 10_000
        old = {
            "type": "input",
            "seq": seq,
            "deadman": True,
            "axes": {"x": 0.0, "y": 0.0, "z": 0.0, "yaw": 0.0, "zoom": 0.0},
        }
        client.send_raw(json.dumps(old))
        client.wait_for(lambda s: s["seq_ack"] == seq, timeout=5)
        bad = {**old, "seq": seq + 1, "axes": {**old["axes"], "view_azimuth": 1.5}}
        client.send_raw(json.dumps(bad))
        time.sleep(0.3)
        state = client.wait_for(lambda s: True, timeout=5)
        assert state["seq_ack"] == seq, "the out-of-range input was not applied"
        assert state["viewpoint"]["learned"] == [0.0, 0.0]
    finally:
        client.close()
