"""Where the RSI answering processes run: never on the control loop's CPU by inheritance.

The control process pins itself to ``LCP_CONTROL_CPU`` before it starts the drivers, and a
child process inherits the CPUs of the thread that starts it. These tests start the
drivers as the control process does (``make_drivers`` from a thread pinned to the loop's
CPU) and read the affinity of the started processes from the kernel.
"""

from __future__ import annotations

import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from app.drivers.rsi_process import RsiAffinityError, RsiDriverProcess
from app.kinematics import CellModel
from app.runtime.robot_drivers import close_drivers, make_drivers, rsi_cpus
from app.settings import Settings

USABLE = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set()
needs_two_cpus = pytest.mark.skipif(len(USABLE) < 2, reason="needs two CPUs to choose between")


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _rsi_settings(tmp_path: Path, **values: object) -> Settings:
    """Both robots on RSI on loopback; no controller is started (the wait is short)."""
    return Settings(
        data_dir=tmp_path,
        fr_driver="rsi",
        gr_driver="rsi",
        rsi_host="127.0.0.1",
        fr_rsi_port=_free_udp_port(),
        gr_rsi_port=_free_udp_port(),
        rsi_connect_timeout_s=0.1,
        **values,
    )


@contextmanager
def _pinned(cpus: set[int]) -> Iterator[None]:
    """This thread on ``cpus`` only, as the control process's main thread is when pinned."""
    os.sched_setaffinity(0, cpus)
    try:
        yield
    finally:
        os.sched_setaffinity(0, USABLE)


def _thread_cpus(pid: int) -> list[set[int]]:
    """The CPUs of every thread of process ``pid`` (the answering thread among them)."""
    tasks = Path(f"/proc/{pid}/task")
    return [os.sched_getaffinity(int(task.name)) for task in tasks.iterdir()]


@needs_two_cpus
def test_with_a_control_cpu_the_rsi_processes_run_on_the_other_cpus(tmp_path: Path, cell: CellModel) -> None:
    loop_cpu = min(USABLE)
    settings = _rsi_settings(tmp_path, control_cpu=loop_cpu)
    with _pinned({loop_cpu}):
        fr, gr = make_drivers(settings, cell, 0.004)
    try:
        assert isinstance(fr, RsiDriverProcess) and isinstance(gr, RsiDriverProcess)
        for driver in (fr, gr):
            assert driver.pid != os.getpid()
            assert os.sched_getaffinity(driver.pid) == USABLE - {loop_cpu}
            threads = _thread_cpus(driver.pid)
            assert len(threads) >= 2 and all(cpus == USABLE - {loop_cpu} for cpus in threads)
            assert driver.link_status()["cpus"] == sorted(USABLE - {loop_cpu})
    finally:
        close_drivers(fr, gr)


@needs_two_cpus
def test_an_rsi_cpu_pins_them_there_whatever_the_parent_runs_on(tmp_path: Path, cell: CellModel) -> None:
    loop_cpu, other = sorted(USABLE)[:2]
    settings = _rsi_settings(tmp_path, control_cpu=loop_cpu, rsi_cpu=loop_cpu)  # next to the loop
    with _pinned({other}):
        fr, gr = make_drivers(settings, cell, 0.004)
    try:
        for driver in (fr, gr):
            assert isinstance(driver, RsiDriverProcess)
            assert all(cpus == {loop_cpu} for cpus in _thread_cpus(driver.pid))
    finally:
        close_drivers(fr, gr)


def test_without_a_control_cpu_they_are_not_pinned(tmp_path: Path, cell: CellModel) -> None:
    settings = _rsi_settings(tmp_path)
    assert rsi_cpus(settings) is None
    fr, gr = make_drivers(settings, cell, 0.004)
    try:
        assert isinstance(fr, RsiDriverProcess)
        assert os.sched_getaffinity(fr.pid) == USABLE
    finally:
        close_drivers(fr, gr)


def test_an_rsi_cpu_the_machine_lacks_is_an_error_not_the_loops_cpu(tmp_path: Path, cell: CellModel) -> None:
    missing = (os.cpu_count() or 1) + 64
    settings = Settings(
        data_dir=tmp_path,
        fr_driver="rsi",
        rsi_host="127.0.0.1",
        fr_rsi_port=_free_udp_port(),
        rsi_cpu=missing,
        rsi_connect_timeout_s=0.1,
    )
    with pytest.raises(RsiAffinityError, match=f"cannot run on CPUs \\[{missing}\\]"):
        make_drivers(settings, cell, 0.004)


def test_the_rsi_cpu_settings_that_cannot_work_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="rsi_cpu pins the RSI answering processes"):
        Settings(data_dir=tmp_path, rsi_cpu=0, rsi_answer="thread")
    with pytest.raises(ValueError, match="where the loop spins"):
        Settings(data_dir=tmp_path, rsi_cpu=1, control_cpu=1, control_wait="spin")
    assert Settings(data_dir=tmp_path, rsi_cpu=0, control_cpu=1, control_wait="spin").rsi_cpu == 0
