"""The control thread's real-time priority (LCP_CONTROL_REALTIME_PRIORITY)."""

from __future__ import annotations

import logging
import os
import threading
import time

import pytest

from app.control import CellController, simulated_drivers
from app.learning import PreferenceMemory
from app.loop.control_loop import ControlLoop
from app.loop.learning_camera import LearningCamera, ZoomParameters
from app.loop.safety import SafetySupervisor


def _fifo_allowed() -> bool:
    """Whether this process may put a thread under SCHED_FIFO (root or CAP_SYS_NICE)."""
    allowed: list[bool] = []

    def probe() -> None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        except OSError:
            allowed.append(False)
        else:
            allowed.append(True)

    thread = threading.Thread(target=probe)
    thread.start()
    thread.join()
    return allowed[0]


def _loop(cell, priority: int) -> ControlLoop:
    fr, gr = simulated_drivers(cell, 0.01)
    camera = LearningCamera(CellController(cell, fr, gr, 0.01), PreferenceMemory(), ZoomParameters())
    return ControlLoop(camera, SafetySupervisor(0.1, 100), 100.0, "admin", "laser_vibrometer",
                       realtime_priority=priority)


def _policy_of_loop_thread(loop: ControlLoop) -> int:
    end = time.monotonic() + 5.0
    while loop.ticks < 5 and time.monotonic() < end:
        time.sleep(0.01)
    return os.sched_getscheduler(loop._thread.native_id)


@pytest.mark.parametrize("priority", [0, 5])
def test_the_loop_thread_runs_under_the_policy_asked_for_when_allowed(cell, priority, caplog) -> None:
    allowed = _fifo_allowed()
    loop = _loop(cell, priority)
    with caplog.at_level(logging.INFO, logger="app.loop.control_loop"):
        loop.start()
        try:
            policy = _policy_of_loop_thread(loop)
        finally:
            loop.stop()
    if priority and allowed:
        assert policy == os.SCHED_FIFO and "SCHED_FIFO priority 5" in caplog.text
    elif priority:
        assert policy == os.SCHED_OTHER and "could not take real-time priority" in caplog.text
    else:
        assert policy == os.SCHED_OTHER and "SCHED_FIFO" not in caplog.text
    assert threading.current_thread() is threading.main_thread()
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # only the loop's thread changed
