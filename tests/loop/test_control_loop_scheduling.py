"""How the control thread is scheduled: real-time priority (LCP_CONTROL_REALTIME_PRIORITY)
and the wait between ticks (LCP_CONTROL_WAIT)."""

from __future__ import annotations

import logging
import os
import threading
import time
from pathlib import Path

import pytest

from app.control import CellController
from app.drivers.simulated_servo import simulated_drivers
from app.learning import PreferenceMemory
from app.loop.control_loop import ControlLoop, spin_until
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


def _loop(cell, priority: int = 0, spin: bool = False) -> ControlLoop:
    fr, gr = simulated_drivers(cell, 0.01)
    camera = LearningCamera(CellController(cell, fr, gr, 0.01), PreferenceMemory(), ZoomParameters())
    return ControlLoop(
        camera,
        SafetySupervisor(0.1, 100),
        100.0,
        "admin",
        "laser_vibrometer",
        realtime_priority=priority,
        spin=spin,
    )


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


def test_spinning_returns_at_the_wake_time_and_not_before() -> None:
    clock = time.perf_counter
    for wait in (0.0, 0.002, 0.01):
        wake = clock() + wait
        spin_until(wake, clock)
        assert clock() >= wake
    spin_until(clock() - 1.0, clock)  # a wake time already past returns at once


def _thread_cpu_seconds(native_id: int) -> float:
    fields = Path(f"/proc/self/task/{native_id}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


@pytest.mark.parametrize("spin", [False, True])
def test_a_spinning_loop_keeps_its_rate_and_never_idles_its_core(cell, spin) -> None:
    loop = _loop(cell, spin=spin)
    loop.start()
    try:
        time.sleep(0.3)  # past the first ticks
        ticks, cpu, began = loop.ticks, _thread_cpu_seconds(loop._thread.native_id), time.monotonic()
        time.sleep(1.0)
        busy = (_thread_cpu_seconds(loop._thread.native_id) - cpu) / (time.monotonic() - began)
        rate = (loop.ticks - ticks) / (time.monotonic() - began)
    finally:
        loop.stop()
    assert 80.0 < rate < 105.0  # the fixed rate, spinning or sleeping (100 Hz)
    if spin:
        assert busy > 0.5  # the thread runs all period long (yielding to any other)
    else:
        assert busy < 0.5  # a step is well under half of a 10 ms period
