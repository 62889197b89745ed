"""Over a real server: the operator aims the tool (yaw and pitch), and the state says whether
the camera sees the tool and how each robot is linked."""

from __future__ import annotations

import time

import numpy as np
import pytest
from support.console_socket import ConsoleSocket
from support.operator_moves import arm

pytestmark = pytest.mark.slow  # a real server


def test_pitch_and_yaw_turn_the_tool_about_its_point_and_the_state_shows_sight_and_links(server):
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        start = arm(client)
        assert start["links"] == {
            "fr": {**start["links"]["fr"], "driver": "sim", "connected": True},
            "gr": {**start["links"]["gr"], "driver": "sim", "connected": True},
        }
        sight = start["visibility"]
        assert sight["visible"] is True and sight["blockers"] == []
        assert sight["clearance_m"] > 0.0 and 0.0 < sight["share_last_minute"] <= 1.0

        for axes in ({"pitch": 1.0}, {"yaw": 1.0}):
            before = client.state
            client.set_input(deadman=True, **axes)
            time.sleep(0.6)
            client.set_input(deadman=True)
            time.sleep(0.3)
            after = client.state
            arm_turn = np.abs(np.subtract(after["gr"]["q"][3:], before["gr"]["q"][3:])).max()
            shift = np.linalg.norm(np.subtract(after["gr"]["tool_position"], before["gr"]["tool_position"]))
            assert arm_turn > 0.1, f"{axes}: the arm turned {arm_turn:.3f} rad"
            assert shift < 0.01, f"{axes}: the tool point moved {shift:.3f} m"
            assert after["mode"] == "running"

        client.send_raw('{"type": "input", "seq": 100000, "axes": {"pitch": 2.0}, "deadman": true}')
        assert "pitch" in str(client.wait_error())
    finally:
        client.close()
