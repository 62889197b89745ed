"""The control core in its own process, behind the control port: typed commands in,
states out, typed errors, and a web side that a hung or dead core cannot stall."""

from __future__ import annotations

import itertools
import json
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from support.polling import wait_until
from support.served_app import start_server
from websockets.sync.client import connect

from app.learning import MRAN
from app.learning.presets import preset_parameters
from app.loop.joystick import JoystickInput
from app.loop.safety import InputSample
from app.runtime.control_port import (
    NOT_RESPONDING,
    CoreError,
    CoreState,
    ReadTiming,
    ReloadMemory,
    ResetEStop,
    SelectTool,
    SetControllerConnected,
    SetOperator,
    SubmitInput,
)
from app.runtime.process_control import ESTOP_CONFIRM_S, READER_LAG_LIMIT_S, ProcessControl
from app.service import Service
from app.settings import Settings

TOOL = "laser_vibrometer"


@pytest.fixture
def service(tmp_path: Path) -> Iterator[Service]:
    """A started service with the control core in its own process."""
    running = Service.build(Settings(data_dir=tmp_path, admin_password="control-process-tests"))
    assert isinstance(running.control, ProcessControl)
    running.start()
    yield running
    running.stop()


def _state(service: Service) -> CoreState:
    return service.control.state()


def _send(service: Service, seq: int, **axes: float | bool) -> None:
    service.control.send(SubmitInput(InputSample(seq, JoystickInput(**axes), time.monotonic())))


def test_states_arrive_and_the_loop_runs_in_another_process(service: Service) -> None:
    first = _state(service).snapshot.tick
    wait_until(lambda: _state(service).snapshot.tick >= first + 20)
    assert service.control.running and service.control.pid != os.getpid()
    timing = service.control.ask(ReadTiming())
    assert timing.ticks > 0 and timing.rate_hz == 100.0


def test_input_moves_the_gantry_robot_and_is_acknowledged(service: Service) -> None:
    acks: list[int] = []
    service.control.add_ack_listener(lambda seq, tick: acks.append(seq))
    service.control.send(SetControllerConnected(True))
    start = _state(service).snapshot.report.cell.tool_position.copy()
    seq = 0
    _send(service, seq, deadman=False)  # a fresh loop needs a release first
    wait_until(lambda: _state(service).snapshot.decision.halt_reason == "deadman released")
    end = time.monotonic() + 1.0
    while time.monotonic() < end:  # 50 Hz, as a console sends
        seq += 1
        _send(service, seq, x=1.0, deadman=True)
        time.sleep(0.02)
    assert _state(service).snapshot.decision.mode == "running"
    moved = _state(service).snapshot.report.cell.tool_position - start
    assert moved[0] > 0.05 and abs(moved[1]) < 0.02
    assert acks and acks[-1] >= seq - 2 and acks == sorted(acks)
    _send(service, seq + 1, deadman=False)
    wait_until(lambda: _state(service).snapshot.decision.mode == "halted")


def test_errors_in_the_child_come_back_as_typed_errors(service: Service) -> None:
    with pytest.raises(CoreError, match="unknown tool") as unknown:
        service.control.ask(SelectTool("no_such_tool"))
    assert unknown.value.kind == "not_found"
    with pytest.raises(CoreError) as unknown_operator:
        service.control.ask(ReloadMemory("nobody", TOOL), timeout=5.0)
    assert unknown_operator.value.kind == "invalid" and "unknown operator" in str(unknown_operator.value)
    service.control.ask(SelectTool("gripper"))
    assert service.control.tool == "gripper"
    assert _state(service).snapshot.tool == "gripper"  # answered once a state shows it


def test_a_tool_change_while_the_robots_move_is_refused(service: Service) -> None:
    service.control.send(SetControllerConnected(True))
    _send(service, 0, deadman=False)
    wait_until(lambda: _state(service).snapshot.decision.halt_reason == "deadman released")
    seq = 1
    _send(service, seq, x=0.5, deadman=True)
    wait_until(lambda: _state(service).snapshot.decision.mode == "running")
    with pytest.raises(CoreError, match="moving") as refused:
        service.control.ask(SelectTool("gripper"))
    assert refused.value.kind == "refused"
    assert _state(service).snapshot.tool == TOOL


def test_a_stored_memory_shows_in_the_next_states(service: Service) -> None:
    net = MRAN.from_units(
        np.array([[2.0, 0.0, 1.0]]),
        np.full((1, 3), 0.3),
        np.array([0.2]),
        **preset_parameters(service.settings.mran_preset),
    )
    state = net.to_state()
    record = service.repository.replace_memory(
        "admin", TOOL, state=state, units=1, parameters=state["params"], preset="test"
    )
    assert service.control.ask(ReloadMemory("admin", TOOL), timeout=5.0) == record.revision
    facts = _state(service).memory  # never an older state's
    assert facts.units == 1 and facts.committed_revision == record.revision
    forgotten = service.repository.forget_memory("admin", TOOL)
    service.control.ask(ReloadMemory("admin", TOOL), timeout=5.0)
    facts = _state(service).memory
    assert facts.units == 0 and facts.committed_revision == forgotten.revision


def test_the_estop_latches_in_the_child(service: Service) -> None:
    service.control.estop("test e-stop")
    assert _state(service).snapshot.decision.mode == "estop"  # at once, on this side
    wait_until(lambda: service.control._state.snapshot.decision.mode == "estop")  # the child's
    time.sleep(2 * ESTOP_CONFIRM_S)
    assert service.control.alive, "a child that confirmed the e-stop is not killed"
    assert _state(service).snapshot.decision.halt_reason == "test e-stop"
    assert service.control.reset_estop() is False
    wait_until(lambda: _state(service).snapshot.decision.mode == "halted")
    assert service.control.ask(ResetEStop()) is False, "no latch left"


def test_an_estop_after_a_reset_reads_as_not_reset_at_once(service: Service) -> None:
    """The web side's latch shows before the child's state does: not with the last reset."""
    service.control.estop("first", by="carol")
    wait_until(lambda: service.control._state.snapshot.decision.mode == "estop")
    service.control.reset_estop(by="bob")
    wait_until(lambda: _state(service).snapshot.estop_reset_by == "bob")
    service.control.estop("again", by="bob")
    snapshot = _state(service).snapshot  # at once: the web side's latch
    assert snapshot.decision.mode == "estop" and snapshot.decision.halt_reason == "again"
    assert snapshot.estop_by == "bob" and snapshot.estop_reset_by is None


def test_an_estop_reset_at_once_does_not_kill_the_child(service: Service) -> None:
    """An e-stop released before any state showed it (within one tick) was still carried
    out by the child, in order: its watch must not take the silence for a hang."""
    pid = service.control.pid
    for _ in range(5):
        service.control.estop("pressed and released")
        service.control.reset_estop()
    time.sleep(2 * ESTOP_CONFIRM_S)
    assert service.control.alive and service.control.pid == pid
    assert _state(service).snapshot.decision.mode == "halted"


def test_a_dead_control_process_reads_as_an_estop(service: Service) -> None:
    os.kill(service.control.pid, signal.SIGKILL)
    # Its end seen (the pipe closed), not only its silence: a silent child reads as halted.
    wait_until(lambda: not service.control.alive, timeout=5.0)
    decision = _state(service).snapshot.decision
    assert decision.mode == "estop" and "control process stopped" in decision.halt_reason
    with pytest.raises(CoreError) as gone:
        service.control.ask(ReadTiming())
    assert gone.value.kind == "unavailable"
    _send(service, 1, deadman=True)  # dropped, never raises into the caller
    service.control.estop("pressed after the crash")  # nothing to stop: no error either
    assert _state(service).snapshot.decision.mode == "estop"


def test_a_stopped_core_reads_as_halted_and_an_estop_kills_it(service: Service) -> None:
    before = _state(service).snapshot
    child = service.control.pid
    os.kill(child, signal.SIGSTOP)
    try:
        wait_until(lambda: _state(service).snapshot.decision.halt_reason == NOT_RESPONDING, timeout=0.5)
        assert _state(service).snapshot.decision.mode == "halted"
        assert not service.control.running
        with pytest.raises(CoreError, match="not responding"):
            service.control.ask(ReadTiming())
        for seq in range(1, 2 * 500):  # a backlog of input never blocks the sender
            _send(service, seq, deadman=True)
        service.control.estop("e-stop while the core hangs", by="admin")
        decision = _state(service).snapshot.decision
        assert decision.mode == "estop" and decision.halt_reason == "e-stop while the core hangs"
        wait_until(lambda: not _alive(child), timeout=5.0)  # killed: it never confirmed
        wait_until(lambda: not service.control.alive)  # and its end seen here
    finally:
        if _alive(child):
            os.kill(child, signal.SIGCONT)
    assert "did not confirm the e-stop" in _state(service).snapshot.decision.halt_reason
    assert service.control.reset_estop(by="admin") is True  # a new core, from where it stood
    after = _state(service).snapshot
    assert service.control.running and service.control.pid != child
    np.testing.assert_allclose(after.report.cell.gr_q, before.report.cell.gr_q, atol=1e-9)
    np.testing.assert_allclose(after.report.cell.fr_q, before.report.cell.fr_q, atol=1e-6)
    assert after.decision.mode == "halted"


def _drive_along_y(service: Service) -> tuple[threading.Event, threading.Event]:
    """An operator in control, sending fresh input at 50 Hz from a thread of its own (as a
    console does): y at full speed while the first event (the deadman) is set, until the
    second is."""
    service.control.send(SetControllerConnected(True))
    held, stop = threading.Event(), threading.Event()

    def operator() -> None:
        seq = 0
        while not stop.is_set():
            seq += 1
            _send(service, seq, deadman=held.is_set(), y=1.0 if held.is_set() else 0.0)
            time.sleep(0.02)

    threading.Thread(target=operator, daemon=True).start()
    return held, stop


def _re_arm(service: Service, held: threading.Event) -> None:
    """Release the deadman of :func:`_drive_along_y`, then press it, until running."""
    held.clear()
    wait_until(lambda: _state(service).snapshot.decision.halt_reason == "deadman released")
    held.set()
    wait_until(lambda: _state(service).snapshot.decision.mode == "running")


def test_a_core_stopped_for_a_moment_resumes_halted_without_a_jump(service: Service) -> None:
    """SIGSTOP the control process for 0.3 s while the operator drives, then SIGCONT: the
    web side shows it as not responding meanwhile; once resumed, the core halts on its own
    ("stalled"), although the input it finds is fresh, moves no axis faster than it did
    while running, and moves again only after the deadman is released and pressed."""
    control = service.control
    held, stop = _drive_along_y(service)  # the operator's deadman; the end of the drive
    try:
        _re_arm(service, held)
        running = [_state(service).snapshot]
        while len(running) < 20:  # the GR's largest step per tick while at speed
            time.sleep(0.02)
            running.append(_state(service).snapshot)
        step = max(
            np.abs(b.report.cell.gr_q - a.report.cell.gr_q).max() / (b.tick - a.tick)
            for a, b in itertools.pairwise(running[5:])
            if b.tick > a.tick
        )
        assert step > 1e-5, "the robot was moving"

        os.kill(control.pid, signal.SIGSTOP)
        try:
            wait_until(lambda: _state(service).snapshot.decision.halt_reason == NOT_RESPONDING, timeout=1.0)
            last = _state(service).snapshot  # the child's last word before it stopped
            time.sleep(0.3)
        finally:
            os.kill(control.pid, signal.SIGCONT)
        wait_until(lambda: _state(service).snapshot.decision.halt_reason != NOT_RESPONDING)
        resumed = _state(service).snapshot  # may be one made before the stop, sent after
        moved = np.abs(resumed.report.cell.gr_q - last.report.cell.gr_q).max()
        assert moved <= step * (resumed.tick - last.tick) * 1.01 + 1e-9, "a jump on resuming"
        deadline = time.monotonic() + 1.0
        while (halted := _state(service).snapshot).decision.mode != "halted":
            assert time.monotonic() < deadline, "not halted within 1 s of resuming"
            time.sleep(0.002)
        assert (
            np.abs(halted.report.cell.gr_q - last.report.cell.gr_q).max()
            <= step * (halted.tick - last.tick) * 1.01 + 1e-9
        ), "a jump before the halt"

        time.sleep(0.3)  # fresh input, the deadman held all along
        still = _state(service).snapshot.decision
        assert still.mode == "halted" and "release and press the deadman" in still.halt_reason
        # The stall comes first; input the child had not read yet may have come next.
        assert still.halt_reason.startswith("control loop stalled for"), still.halt_reason
        _re_arm(service, held)
    finally:
        stop.set()


def test_a_reader_behind_on_a_speaking_child_is_not_a_hung_core(service: Service) -> None:
    """This process starved of the CPU leaves states unread in the pipe: the child speaks,
    so it is not "not responding", until the reader is over a second behind."""
    control = service.control
    gate, reading = threading.Event(), threading.Event()
    link = control._link
    assert link is not None
    accept = link._on_state  # the link hands each state read to the supervisor here

    def held_accept(state: CoreState) -> None:  # the reader thread stops here while held
        reading.set()
        gate.wait()
        accept(state)

    link._on_state = held_accept
    try:
        assert reading.wait(1.0)
        last_read = control._received_at  # [s] monotonic: the reader holds from here on
        time.sleep(0.3)  # well past 3 periods + 50 ms without a state read
        assert control.running
        assert _state(service).snapshot.decision.halt_reason != NOT_RESPONDING
        wait_until(lambda: not control.running, timeout=2.0)  # over the lag limit
        assert time.monotonic() - last_read >= READER_LAG_LIMIT_S, "not before the lag limit"
        assert _state(service).snapshot.decision.halt_reason == NOT_RESPONDING
    finally:
        link._on_state = accept
        gate.set()
    wait_until(lambda: control.running, timeout=2.0)
    assert _state(service).snapshot.decision.halt_reason != NOT_RESPONDING


def test_a_core_shown_as_not_responding_halts_although_it_ran_on(service: Service) -> None:
    """The web side's reader held for over the lag limit while the operator drives: the
    control process runs on, but the state says "not responding", so the process is told
    to halt, and it waits for the deadman re-pressed, naming why."""
    control = service.control
    held, stop = _drive_along_y(service)
    gate, reading = threading.Event(), threading.Event()
    link = control._link
    assert link is not None
    accept = link._on_state  # the link hands each state read to the supervisor here

    def held_accept(state: CoreState) -> None:  # the reader thread stops here while held
        if gate.is_set():
            return accept(state)
        reading.set()
        gate.wait()
        accept(state)

    try:
        _re_arm(service, held)
        link._on_state = held_accept
        assert reading.wait(1.0)
        wait_until(lambda: _state(service).snapshot.decision.halt_reason == NOT_RESPONDING, timeout=3.0)
        gate.set()
        link._on_state = accept
        wait_until(lambda: "release and press" in (_state(service).snapshot.decision.halt_reason or ""))
        halted = _state(service).snapshot
        assert halted.decision.halt_reason == (f"{NOT_RESPONDING}; release and press the deadman to resume")
        time.sleep(0.2)  # the halt ramp (0.1 s) is over
        stopped = _state(service).snapshot
        time.sleep(0.3)  # fresh input, the deadman held all along: nothing moves
        still = _state(service).snapshot
        assert still.decision.mode == "halted"
        np.testing.assert_allclose(still.report.cell.gr_q, stopped.report.cell.gr_q, atol=1e-9)
        _re_arm(service, held)
    finally:
        gate.set()
        link._on_state = accept
        stop.set()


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


def _control_children(pid: int) -> list[int]:
    """The server's control process: forked by the server's multiprocessing fork server, so
    a child of that child (its RSI driver processes would be its own children)."""
    fork_servers = [
        child
        for child in _children(pid)
        if "multiprocessing.forkserver" in (Path("/proc") / str(child) / "cmdline").read_text()
    ]
    return [grandchild for server in fork_servers for grandchild in _children(server)]


@pytest.mark.slow
def test_the_child_halts_and_exits_when_the_server_is_killed(tmp_path: Path) -> None:
    server = start_server(tmp_path / "data")
    try:
        children = _control_children(server.process.pid)
        assert len(children) == 1
        child = children[0]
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
        os.kill(_control_children(server.process.pid)[0], signal.SIGKILL)
        wait_until(lambda: httpx.get(f"{server.http}/api/health").json()["loop_running"] is False)
        assert httpx.get(f"{server.http}/api/health").status_code == 503
        state = httpx.get(f"{server.http}/api/state", headers=auth).json()
        assert state["mode"] == "estop" and "control process stopped" in state["halt_reason"]
        answer = httpx.put(f"{server.http}/api/session", json={"tool": "gripper"}, headers=auth)
        assert answer.status_code == 503 and "control process" in answer.json()["detail"]
        reset = httpx.post(f"{server.http}/api/estop/reset", headers=auth)
        assert reset.status_code == 200 and "restarted" in reset.json()["halt_reason"]
        assert httpx.get(f"{server.http}/api/health").json()["loop_running"] is True
        assert (
            httpx.put(f"{server.http}/api/session", json={"tool": "gripper"}, headers=auth).status_code == 200
        )
    finally:
        server.stop()


def _next_state(socket, timeout: float = 2.0) -> dict:
    """The next ``state`` message of a console websocket."""
    end = time.monotonic() + timeout
    while True:
        message = json.loads(socket.recv(timeout=max(0.01, end - time.monotonic())))
        if message["type"] == "state":
            return message


def _fresh_state(socket, timeout: float = 5.0) -> dict:
    """A state sent after this call: the queued ones (in the client, and in the socket's
    buffers behind it) are read past, until a state that had to be waited for."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        began = time.monotonic()
        message = json.loads(socket.recv(timeout=max(0.01, end - began)))
        if message["type"] == "state" and time.monotonic() - began > 0.005:
            return message
    raise TimeoutError("no fresh state")


@pytest.mark.slow
def test_a_hung_core_stalls_nothing_on_the_web_side(tmp_path: Path) -> None:
    """SIGSTOP the control process: the state says halted within half a second, an e-stop
    from a websocket is answered at once (long before the core is killed for not
    confirming it), and REST and a second websocket keep answering throughout."""
    server = start_server(tmp_path / "data")
    child = _control_children(server.process.pid)[0]
    token = server.login()
    auth = {"Authorization": f"Bearer {token}"}
    try:
        with (
            connect(server.ws, additional_headers=auth, open_timeout=10) as console,
            connect(server.ws, additional_headers=auth, open_timeout=10) as observer,
        ):
            console.send(json.dumps({"type": "take_control"}))
            before = _next_state(console)
            os.kill(child, signal.SIGSTOP)
            stopped_at = time.monotonic()
            wait_until(lambda: _fresh_state(observer)["halt_reason"] == NOT_RESPONDING, timeout=0.5)
            rest = httpx.get(f"{server.http}/api/state", headers=auth, timeout=2.0).json()
            assert rest["mode"] == "halted" and rest["halt_reason"] == NOT_RESPONDING
            health = httpx.get(f"{server.http}/api/health", timeout=2.0)
            assert health.status_code == 503 and health.json()["loop_running"] is False
            assert time.monotonic() - stopped_at < ESTOP_CONFIRM_S * 5  # nothing waited on it

            _fresh_state(console)
            console.send(json.dumps({"type": "estop"}))
            sent = time.monotonic()
            while (state := _next_state(console))["mode"] != "estop":
                pass
            answered = time.monotonic() - sent
            assert _alive(child) and answered < ESTOP_CONFIRM_S, (
                "the e-stop was answered while the core still hung, before its kill"
            )
            assert "e-stop from admin's console" in state["halt_reason"]
            posted = httpx.post(f"{server.http}/api/estop", headers=auth, timeout=2.0)
            assert posted.status_code == 200 and posted.json()["mode"] == "estop"
            assert _fresh_state(observer)["mode"] == "estop"  # the second socket keeps answering
            wait_until(lambda: not _alive(child), timeout=5.0)
            wait_until(lambda: "did not confirm the e-stop" in _fresh_state(observer)["halt_reason"])

            reset = httpx.post(f"{server.http}/api/estop/reset", headers=auth, timeout=30.0)
            assert reset.status_code == 200 and "restarted" in reset.json()["halt_reason"]
            # The new core's state (a socket may still deliver the old one's last states).
            after = httpx.get(f"{server.http}/api/state", headers=auth, timeout=2.0).json()
            assert after["mode"] == "halted", after["halt_reason"]
            wait_until(lambda: _fresh_state(observer)["mode"] == "halted")  # the socket too
            np.testing.assert_allclose(after["gr"]["q"], before["gr"]["q"], atol=1e-6)
            np.testing.assert_allclose(after["fr"]["q"], before["fr"]["q"], atol=1e-3)
            assert httpx.get(f"{server.http}/api/health").status_code == 200
    finally:
        if _alive(child):
            os.kill(child, signal.SIGCONT)
        server.stop()


def test_a_restarted_control_process_keeps_the_session_and_needs_a_new_deadman_press(
    service: Service,
) -> None:
    service.control.send(SetOperator("admin"))
    service.control.ask(SelectTool("gripper"))
    service.control.send(SetControllerConnected(True))
    first = service.control.pid
    os.kill(first, signal.SIGKILL)
    wait_until(lambda: not service.control.running, timeout=5.0)
    assert service.control.reset_estop() is True
    assert service.control.running and service.control.pid != first
    assert service.control.tool == "gripper"
    wait_until(lambda: _state(service).snapshot.tool == "gripper")
    modes = set()
    for seq in range(1, 16):  # held through the crash, fresh at 50 Hz: not enough to move
        _send(service, seq, deadman=True)
        time.sleep(0.02)
        modes.add(_state(service).snapshot.decision.mode)
    assert modes == {"halted"}
    assert "deadman" in _state(service).snapshot.decision.halt_reason
    _send(service, 16, deadman=False)
    time.sleep(0.02)
    _send(service, 17, deadman=True)
    wait_until(lambda: _state(service).snapshot.decision.mode == "running")
    with pytest.raises(CoreError, match="running"):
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
    line = next(row for row in Path(path).read_text().splitlines() if row.startswith("Cpus_allowed_list:"))
    cpus: set[int] = set()
    for part in line.split(":", 1)[1].strip().split(","):
        low, _, high = part.partition("-")
        cpus.update(range(int(low), int(high or low) + 1))
    return cpus


def _process_cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime + stime


def _threads_cpus(pid: int) -> list[set[int]]:
    """The CPUs each live thread of ``pid`` may run on (a thread that ends meanwhile is
    left out: it runs nowhere)."""
    found = []
    for name in os.listdir(f"/proc/{pid}/task"):
        try:
            found.append(_cpus_allowed(pid, int(name)))
        except FileNotFoundError:
            continue
    return found


def test_a_pinned_control_process_has_its_cpu_and_the_web_server_keeps_off_it(
    tmp_path: Path,
) -> None:
    ours = os.sched_getaffinity(0)
    cpu = max(ours)
    running = Service.build(
        Settings(
            data_dir=tmp_path,
            admin_password="control-process-tests",
            control_cpu=cpu,
            control_wait="spin",
            control_rate_hz=250.0,
        )
    )
    running.start()
    try:
        child = running.control.pid
        assert all(cpus == {cpu} for cpus in _threads_cpus(child))
        server_cpus = _threads_cpus(os.getpid())
        if len(ours) > 1:  # with one CPU only, the web server shares it (and says so)
            assert all(cpus == ours - {cpu} for cpus in server_cpus)
        first = running.control.state().snapshot.tick
        wait_until(lambda: running.control.state().snapshot.tick >= first + 100)  # it keeps time
        assert running.control.ask(ReadTiming()).rate_hz == 250.0
        cpu_before, began = _process_cpu_seconds(child), time.monotonic()
        time.sleep(1.0)
        busy = (_process_cpu_seconds(child) - cpu_before) / (time.monotonic() - began)
        assert busy > 0.5  # spinning: the loop's core never idles
    finally:
        running.stop()
    assert os.sched_getaffinity(0) == ours  # the web server's CPUs come back on stop
    assert all(cpus == ours for cpus in _threads_cpus(os.getpid()))


def test_a_cpu_the_machine_does_not_have_stops_the_start_with_the_reason(tmp_path: Path) -> None:
    ours = os.sched_getaffinity(0)
    missing = (os.cpu_count() or 1) + 64
    failing = Service.build(
        Settings(data_dir=tmp_path, admin_password="control-process-tests", control_cpu=missing)
    )
    with pytest.raises(CoreError, match=f"cannot pin to CPUs \\[{missing}\\]"):
        failing.start()
    assert os.sched_getaffinity(0) == ours and not failing.control.running


def _parent(pid: int) -> int:
    return int((Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[1])


def test_a_sigterm_to_the_process_group_leaves_the_childs_stop_sequence_to_be_waited_for(
    service: Service,
) -> None:
    """systemd's stop or ``timeout`` signals the whole group, the fork server of the control
    processes with it: it must outlive the signal, or the service can neither wait for the
    child's stop (halt, commit) nor kill a hung child."""
    child = service.control.pid
    assert child is not None
    fork_server = _parent(child)
    assert fork_server != os.getpid()
    os.kill(fork_server, signal.SIGTERM)
    time.sleep(0.3)
    assert _alive(fork_server), "the fork server ended on SIGTERM"
    service.control.stop()
    assert not _alive(child), "stop returned while the child still ran"
    process = service.control._process
    assert process is not None and process.exitcode == 0


def test_two_resets_at_once_after_a_crash_start_one_child(service: Service) -> None:
    """The console's reset button clicked twice, or two operators' resets: one new child,
    running, and no other left behind."""
    old = service.control.pid
    assert old is not None
    fork_server = _parent(old)
    os.kill(old, signal.SIGKILL)
    wait_until(lambda: not service.control.alive, timeout=5.0)
    barrier = threading.Barrier(2)
    answers: list[bool] = []

    def reset() -> None:
        barrier.wait()
        answers.append(service.control.reset_estop("admin"))

    threads = [threading.Thread(target=reset) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(30.0)
    assert sorted(answers) == [False, True]  # one restarted, the other reset the new child
    assert service.control.running
    wait_until(lambda: [p for p in _children(fork_server) if _alive(p)] == [service.control.pid], timeout=5.0)
