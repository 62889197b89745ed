"""The control core in its own process, seen through the service's proxies."""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from polling import wait_until
from served_app import start_server

from app.kinematics import KinematicsError
from app.learning import MRANError
from app.loop.joystick import JoystickInput
from app.loop.safety import InputSample
from app.runtime.control_client import ControlProcess, ControlProcessError
from app.service import Service
from app.settings import Settings

TOOL = "laser_vibrometer"


@pytest.fixture
def service(tmp_path: Path) -> Iterator[Service]:
    """A started service with the control core in its own process."""
    running = Service.build(Settings(data_dir=tmp_path, admin_password="control-process-tests"))
    assert isinstance(running.control, ControlProcess)
    running.start()
    yield running
    running.stop()


def _send(service: Service, seq: int, **axes: float | bool) -> None:
    service.loop.submit_input(InputSample(seq, JoystickInput(**axes), time.monotonic()))


def test_snapshots_arrive_and_the_loop_runs_in_another_process(service: Service) -> None:
    first = service.loop.snapshot.tick
    wait_until(lambda: service.loop.snapshot.tick >= first + 20)
    assert service.loop.running and service.control.pid != os.getpid()
    timing = service.loop.timing()
    assert timing["ticks"] > 0 and timing["rate_hz"] == 100.0


def test_input_moves_the_gantry_robot_and_is_acknowledged(service: Service) -> None:
    acks: list[int] = []
    service.loop.add_ack_listener(lambda seq, tick: acks.append(seq))
    service.loop.set_controller_connected(True)
    start = service.loop.snapshot.report.cell.tool_position.copy()
    seq = 0
    _send(service, seq, deadman=False)  # a fresh loop needs a release first
    wait_until(lambda: service.loop.snapshot.decision.halt_reason == "deadman released")
    end = time.monotonic() + 1.0
    while time.monotonic() < end:  # 50 Hz, as a console sends
        seq += 1
        _send(service, seq, x=1.0, deadman=True)
        time.sleep(0.02)
    assert service.loop.snapshot.decision.mode == "running"
    moved = service.loop.snapshot.report.cell.tool_position - start
    assert moved[0] > 0.05 and abs(moved[1]) < 0.02
    assert acks and acks[-1] >= seq - 2 and acks == sorted(acks)
    _send(service, seq + 1, deadman=False)
    wait_until(lambda: service.loop.snapshot.decision.mode == "halted")


def test_errors_in_the_child_come_back_as_their_own_types(service: Service) -> None:
    with pytest.raises(KinematicsError, match="unknown tool"):
        service.loop.select_tool("no_such_tool")
    with pytest.raises(MRANError):
        service.memory.load("admin", TOOL, {"format": "not a network"})
    service.loop.select_tool("gripper")
    assert service.loop.tool == "gripper"
    wait_until(lambda: service.loop.snapshot.tool == "gripper")


def test_a_memory_change_shows_in_the_next_snapshots(service: Service) -> None:
    from app.learning import MRAN

    net = MRAN.from_units(np.array([[2.0, 0.0, 1.0]]), np.full((1, 3), 0.3), np.array([0.2]),
                          **service.memory.params)
    service.memory.load("admin", TOOL, net.to_state(), revision=7)
    assert service.memory.n_units("admin", TOOL) == 1  # never the older snapshot's 0
    assert service.memory.calc("admin", TOOL, [2.0, 0.0, 1.0]) == pytest.approx(0.2)
    service.writer.set_committed("admin", TOOL, 7)
    assert service.writer.committed_revision("admin", TOOL) == 7
    assert service.memory.forget("admin", TOOL) == 8
    assert service.memory.n_units("admin", TOOL) == 0


def test_the_estop_latches_in_the_child(service: Service) -> None:
    service.loop.estop("test e-stop")
    wait_until(lambda: service.loop.snapshot.decision.mode == "estop")
    assert service.loop.snapshot.decision.halt_reason == "test e-stop"
    assert service.loop.reset_estop() is True
    wait_until(lambda: service.loop.snapshot.decision.mode == "halted")
    assert service.loop.reset_estop() is False


def test_a_dead_control_process_reads_as_an_estop(service: Service) -> None:
    os.kill(service.control.pid, signal.SIGKILL)
    wait_until(lambda: not service.loop.running, timeout=5.0)
    decision = service.loop.snapshot.decision
    assert decision.mode == "estop" and "control process stopped" in decision.halt_reason
    with pytest.raises(ControlProcessError):
        service.loop.timing()
    _send(service, 1, deadman=True)  # dropped, never raises into the caller
    service.loop.estop("pressed after the crash")  # nothing to stop: no error either
    assert service.loop.snapshot.decision.mode == "estop"


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.slow
def test_the_child_halts_and_exits_when_the_server_is_killed(tmp_path: Path) -> None:
    server = start_server(tmp_path / "data")
    try:
        children = _children(server.process.pid)
        assert len(children) == 1
        child = children[0]
        assert "app.runtime.control_process" in (Path("/proc") / str(child) / "cmdline").read_text()
        server.kill()
        wait_until(lambda: not _alive(child), timeout=15.0)
    finally:
        if server.process.poll() is None:
            server.stop()


@pytest.mark.slow
def test_the_api_says_when_the_control_process_is_gone(tmp_path: Path) -> None:
    server = start_server(tmp_path / "data")
    try:
        auth = {"Authorization": f"Bearer {server.login()}"}
        assert httpx.get(f"{server.http}/api/health").json()["loop_running"] is True
        os.kill(_children(server.process.pid)[0], signal.SIGKILL)
        wait_until(lambda: httpx.get(f"{server.http}/api/health").json()["loop_running"] is False)
        state = httpx.get(f"{server.http}/api/state", headers=auth).json()
        assert state["mode"] == "estop" and "control process stopped" in state["halt_reason"]
        answer = httpx.put(f"{server.http}/api/session", json={"tool": "gripper"}, headers=auth)
        assert answer.status_code == 503 and "control process" in answer.json()["detail"]
        reset = httpx.post(f"{server.http}/api/estop/reset", headers=auth)
        assert reset.status_code == 200 and "restarted" in reset.json()["halt_reason"]
        assert httpx.get(f"{server.http}/api/health").json()["loop_running"] is True
        assert httpx.put(f"{server.http}/api/session", json={"tool": "gripper"},
                         headers=auth).status_code == 200
    finally:
        server.stop()


def test_a_restarted_control_process_keeps_the_session_and_needs_a_new_deadman_press(
        service: Service) -> None:
    service.loop.set_operator("admin")
    service.loop.select_tool("gripper")
    service.loop.set_controller_connected(True)
    first = service.control.pid
    os.kill(first, signal.SIGKILL)
    wait_until(lambda: not service.loop.running, timeout=5.0)
    service.control.restart()
    assert service.loop.running and service.control.pid != first
    assert service.loop.tool == "gripper"
    wait_until(lambda: service.loop.snapshot.tool == "gripper")
    modes = set()
    for seq in range(1, 16):  # held through the crash, fresh at 50 Hz: not enough to move
        _send(service, seq, deadman=True)
        time.sleep(0.02)
        modes.add(service.loop.snapshot.decision.mode)
    assert modes == {"halted"}
    assert "deadman" in service.loop.snapshot.decision.halt_reason
    _send(service, 16, deadman=False)
    time.sleep(0.02)
    _send(service, 17, deadman=True)
    wait_until(lambda: service.loop.snapshot.decision.mode == "running")
    with pytest.raises(ControlProcessError, match="running"):
        service.control.restart()


def test_a_service_stops_its_child(tmp_path: Path) -> None:
    running = Service.build(Settings(data_dir=tmp_path, admin_password="control-process-tests"))
    running.start()
    pid = running.control.pid
    stopper = threading.Thread(target=running.stop)
    stopper.start()
    stopper.join(15.0)
    assert not stopper.is_alive() and not _alive(pid)


def _cpus_allowed(pid: int, thread_id: int | None = None) -> set[int]:
    """CPUs a process (or one of its threads) may run on, from /proc."""
    path = f"/proc/{pid}/task/{thread_id}/status" if thread_id else f"/proc/{pid}/status"
    line = next(row for row in Path(path).read_text().splitlines()
                if row.startswith("Cpus_allowed_list:"))
    cpus: set[int] = set()
    for part in line.split(":", 1)[1].strip().split(","):
        low, _, high = part.partition("-")
        cpus.update(range(int(low), int(high or low) + 1))
    return cpus


def _process_cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def _thread_ids(pid: int) -> list[int]:
    return [int(name) for name in os.listdir(f"/proc/{pid}/task")]


def test_a_pinned_control_process_has_its_cpu_and_the_web_server_keeps_off_it(
    tmp_path: Path,
) -> None:
    ours = os.sched_getaffinity(0)
    cpu = max(ours)
    running = Service.build(Settings(data_dir=tmp_path, admin_password="control-process-tests",
                                     control_cpu=cpu, control_wait="spin",
                                     control_rate_hz=250.0))
    running.start()
    try:
        child = running.control.pid
        assert all(_cpus_allowed(child, t) == {cpu} for t in _thread_ids(child))
        server_cpus = [_cpus_allowed(os.getpid(), t) for t in _thread_ids(os.getpid())]
        if len(ours) > 1:  # with one CPU only, the web server shares it (and says so)
            assert all(cpus == ours - {cpu} for cpus in server_cpus)
        first = running.loop.snapshot.tick
        wait_until(lambda: running.loop.snapshot.tick >= first + 100)  # it keeps time
        assert running.loop.timing()["rate_hz"] == 250.0
        cpu_before, began = _process_cpu_seconds(child), time.monotonic()
        time.sleep(1.0)
        busy = (_process_cpu_seconds(child) - cpu_before) / (time.monotonic() - began)
        assert busy > 0.5  # spinning: the loop's core never idles
    finally:
        running.stop()
    assert os.sched_getaffinity(0) == ours  # the web server's CPUs come back on stop
    assert all(_cpus_allowed(os.getpid(), t) == ours for t in _thread_ids(os.getpid()))


def test_a_cpu_the_machine_does_not_have_stops_the_start_with_the_reason(tmp_path: Path) -> None:
    ours = os.sched_getaffinity(0)
    missing = (os.cpu_count() or 1) + 64
    failing = Service.build(Settings(data_dir=tmp_path, admin_password="control-process-tests",
                                     control_cpu=missing))
    with pytest.raises(ControlProcessError, match=f"cannot pin to CPUs \\[{missing}\\]"):
        failing.start()
    assert os.sched_getaffinity(0) == ours and not failing.loop.running
