"""The RSI driver in a process of its own, against the simulated controller on loopback."""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterator

import numpy as np
import pytest
from support.polling import wait_until

from app.drivers.rsi import RsiConnectionError
from app.drivers.rsi_process import RsiDriverProcess, build_rsi_driver_process
from app.drivers.sim.kr_c4 import simulator_for_cell
from app.kinematics import CellModel


@pytest.fixture
def fr(cell: CellModel) -> Iterator[RsiDriverProcess]:
    """The FR's driver answering from a child process, on a free loopback port."""
    driver = build_rsi_driver_process(cell, "fr", "127.0.0.1", 0, link_timeout_s=1.0)  # stall-proof
    yield driver
    driver.close()


def test_the_child_answers_follows_commands_and_holds(fr: RsiDriverProcess, cell: CellModel) -> None:
    with pytest.raises(RsiConnectionError, match=f"port {fr.address[1]}"):
        fr.wait_connected(0.1)
    assert "FR robot not connected" in (fr.fault or "")
    assert fr.read_positions() == pytest.approx(cell.neutral()[cell.fr.q_slice])
    with simulator_for_cell("fr", fr.address, cycle_s=0.004, ipoc_start=2**62, timeout=10**6) as robot:
        fr.wait_connected(10.0)
        assert fr.fault is None
        q0 = fr.read_positions()
        target = q0 + np.radians([5.0, 0, 0, 0, 0, 10.0])
        fr.command_positions(target)
        wait_until(lambda: abs(robot.correction()["A6"] - 10.0) < 1e-6)
        wait_until(lambda: abs(fr.read_positions()[5] - target[5]) < 1e-6)
        fr.command_positions(q0 + np.radians([35.0, 0, 0, 0, 0, 10.0]))  # A1: 30° more, ~0.3 s
        time.sleep(0.1)
        fr.hold()
        wait_until(lambda: fr.link_status()["at_rest"], timeout=5.0)
        time.sleep(0.05)  # the answers in flight reach the controller
        held = robot.correction()
        time.sleep(0.1)
        assert robot.correction() == held and held["A1"] < 34.0  # ramped to rest short of the target
        assert robot.stop_reason is None  # no step the controller's monitoring would refuse
        records = [r for r in robot.history if r.on_time]
        status = fr.link_status()
    assert robot.history[0].ipoc == 2**62 and robot.history[0].correction == (0.0,) * 6
    steps = [
        np.abs(np.subtract(b.correction, a.correction)) / ((b.ipoc - a.ipoc) // 4)
        for a, b in itertools.pairwise(records)
    ]
    assert (np.max(steps, axis=0) <= fr_max_step(cell) + 1e-5).all()
    assert status["driver"] == "rsi" and status["connected"] and status["process"] > 0
    assert status["ipoc"] > 2**62


def fr_max_step(cell: CellModel) -> np.ndarray:
    """The FR's per-cycle correction limit [deg] at 4 ms."""
    return np.degrees(cell.fr.velocity_limit) * 0.004


def test_a_refused_command_and_a_lost_link_reach_the_parent(fr: RsiDriverProcess, cell: CellModel) -> None:
    with simulator_for_cell("fr", fr.address, cycle_s=0.004, timeout=10**6) as robot:
        fr.wait_connected(10.0)
        q = fr.read_positions()
        q[2] = cell.fr.upper[2] + 0.1
        fr.command_positions(q)
        wait_until(lambda: fr.fault == "FR command refused: A3 outside the joint limits")
        wait_until(lambda: robot.cycles > 30)
        assert all(r.correction == (0.0,) * 6 for r in robot.history)
        assert fr.clear_fault()
    wait_until(lambda: not fr.connected, timeout=5.0)
    assert fr.fault == "FR robot link lost: no RSI packet for 1000 ms"
