"""The service driving two real robots over KUKA RSI: ``serve`` with both drivers on ``rsi``
against two simulated KR C4 controllers on loopback (the FR with 6 axes, the GR with 6 plus
its gantry as E1..E3), the console's websocket driving it as an operator would."""

from __future__ import annotations

import re
import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass

import httpx
import numpy as np
import pytest
from support.console_socket import ConsoleSocket
from support.operator_moves import arm
from support.polling import wait_until
from support.served_app import ServerProcess, start_server

from app.drivers.sim.kr_c4 import RsiRobotSimulator, setpoint_figures, simulator_for_cell

CYCLE_S = 0.004  # the robots' RSI cycle (#IPO_FAST)
IPOC_START = 2**62  # a controller's timestamp far beyond 32 bits: echoed as it is
pytestmark = pytest.mark.slow


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _bound(port: int) -> bool:
    """Whether something (the service's driver) has bound UDP ``port`` on loopback."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return True
        return False


@dataclass
class Robots:
    """The two simulated controllers of a cell (replaced when a session restarts)."""

    fr_port: int
    gr_port: int
    fr: RsiRobotSimulator | None = None
    gr: RsiRobotSimulator | None = None

    def start(self, robot: str, start: list[float] | None = None, timeout: int = 10**6) -> RsiRobotSimulator:
        """Start a controller's RSI session (RSI_ON) once the service listens for it."""
        port = self.fr_port if robot == "fr" else self.gr_port
        deadline = time.monotonic() + 60.0
        while not _bound(port):
            assert time.monotonic() < deadline, f"the service never bound the {robot} RSI port"
            time.sleep(0.02)
        simulator = simulator_for_cell(
            robot, ("127.0.0.1", port), cycle_s=CYCLE_S, start=start, ipoc_start=IPOC_START, timeout=timeout
        ).start()
        setattr(self, robot, simulator)
        return simulator

    def stop(self) -> None:
        """Stop both controllers."""
        for simulator in (self.fr, self.gr):
            if simulator is not None:
                simulator.stop()


def _serve(
    tmp_path, robots: Robots, poses: dict[str, list[float]] | None = None, own_group: bool = False
) -> ServerProcess:
    """``serve`` on RSI for both robots, the controllers starting their sessions meanwhile
    (at ``poses`` [deg]/[mm], A1..A6 then E1..E3; default: the cell's ready and home)."""
    poses = poses or {}
    starters = [
        threading.Thread(target=robots.start, args=(robot, poses.get(robot)), daemon=True)
        for robot in ("fr", "gr")
    ]
    for starter in starters:
        starter.start()
    server = start_server(
        tmp_path / "data",
        own_group=own_group,
        LCP_FR_DRIVER="rsi",
        LCP_GR_DRIVER="rsi",
        LCP_RSI_HOST="127.0.0.1",
        LCP_FR_RSI_PORT=str(robots.fr_port),
        LCP_GR_RSI_PORT=str(robots.gr_port),
        LCP_RSI_CYCLE_MS="4",
        # A link is lost after 1 s of silence here, not the default 100 ms: a stall of this
        # shared test machine must not end the session mid-test (the 100 ms watch has a
        # driver test of its own, tests/drivers/test_rsi_driver.py).
        LCP_RSI_LINK_TIMEOUT_MS="1000",
    )
    for starter in starters:
        starter.join(10.0)
    return server


@pytest.fixture
def robots() -> Iterator[Robots]:
    """Two controllers' ports (their sessions start in each test)."""
    cell = Robots(_free_udp_port(), _free_udp_port())
    yield cell
    cell.stop()


def _values(correction: dict[str, float]) -> np.ndarray:
    return np.array(list(correction.values()))


def _held(simulator: RsiRobotSimulator, seconds: float = 0.5) -> float:
    """Largest change of the robot's applied correction over ``seconds`` [deg]/[mm]."""
    before = _values(simulator.correction())
    time.sleep(seconds)
    return float(np.max(np.abs(_values(simulator.correction()) - before)))


def test_two_real_robots_track_learn_hold_and_survive_a_lost_link(tmp_path, robots):
    server = _serve(tmp_path, robots)
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        state = client.wait_for(lambda s: all(link["connected"] for link in s["links"].values()), timeout=15)
        for name in ("fr", "gr"):
            link = state["links"][name]
            assert link["driver"] == "rsi" and link["ipoc"] >= IPOC_START
            assert link["cycle_ms"] == pytest.approx(4.0, abs=1.0)
        assert robots.fr.refused_answers == robots.gr.refused_answers == 0

        # The camera tracks the jogged GR: the gantry (E axes) and the arm both move.
        start = arm(client, timeout=15)
        client.set_input(deadman=True, y=1.0)
        time.sleep(1.0)
        client.set_input(deadman=True)
        time.sleep(1.0)  # the camera settles on the tool
        moved = client.state
        travelled = np.linalg.norm(np.subtract(moved["gr"]["tool_position"], start["gr"]["tool_position"]))
        assert travelled > 0.1, f"the GR tool moved {travelled:.3f} m"
        assert np.abs(_values(robots.gr.correction())).max() > 1.0
        assert np.abs(_values(robots.fr.correction())).max() > 0.1, "the camera platform did not follow"
        assert moved["pointing_error_deg"] < 2.0
        assert moved["mode"] == "running"

        # The zoom is taught, then kept.
        client.set_input(deadman=True, zoom=-1.0)
        time.sleep(1.5)
        client.set_input(deadman=True)
        # Committed, and the offset taught (the first commits may come while it still grows).
        taught = client.wait_for(
            lambda s: s["memory"]["revision"] > 0 and s["zoom"]["learned_offset"] < -0.05, timeout=10
        )
        assert taught["memory"]["units"] >= 1

        # Deadman released, then an e-stop: the robots hold (the corrections stay constant).
        client.set_input(deadman=False)
        client.wait_for(lambda s: s["halt_reason"] == "deadman released", timeout=5)
        time.sleep(0.3)  # the halt ramp (0.1 s) is over
        assert _held(robots.fr) < 1e-9 and _held(robots.gr) < 1e-9
        answer = httpx.post(server.http + "/api/estop", headers={"Authorization": f"Bearer {server.login()}"})
        assert answer.status_code < 300
        client.wait_for(lambda s: s["mode"] == "estop", timeout=5)
        assert _held(robots.fr) < 1e-9 and _held(robots.gr) < 1e-9

        # The FR's controller goes silent while the deadman is held: the loop halts, naming it.
        token = server.login()
        httpx.post(server.http + "/api/estop/reset", headers={"Authorization": f"Bearer {token}"})
        arm(client, timeout=15)
        stopped_at = robots.fr.setpoint()
        robots.fr.stop()
        lost = client.wait_for(lambda s: "FR robot link lost" in (s["halt_reason"] or ""), timeout=5)
        assert lost["mode"] != "running"
        client.wait_for(lambda s: s["links"]["fr"]["connected"] is False, timeout=2)  # read at 5 Hz

        # A new RSI session from where the robot stands: no jump, and the deadman re-pressed.
        fr = robots.start("fr", start=list(stopped_at.values()))
        back = client.wait_for(lambda s: s["links"]["fr"]["connected"], timeout=5)
        assert back["links"]["fr"]["sessions"] == 2
        time.sleep(0.3)
        assert np.abs(_values(fr.correction())).max() < 1e-9, "the new session's first answers move"
        time.sleep(0.3)  # the deadman has been held all along
        held = client.state
        assert held["mode"] == "halted", "motion resumed without the deadman re-pressed"
        assert held["halt_reason"].endswith("; release and press the deadman to resume")
        assert re.fullmatch(
            r"(.+, then )?FR robot link lost[^;]*(, then .+)?; release and press "
            r"the deadman to resume",
            held["halt_reason"],
        ), f"the cause of the halt is kept: {held['halt_reason']}"
        arm(client, timeout=15)
        client.set_input(deadman=True, x=-1.0)
        time.sleep(0.8)
        client.set_input(deadman=True)
        assert client.state["mode"] == "running"
        # No jump after the new session: the controllers' speed and acceleration monitoring
        # (which stops RSI on any step) saw none, and the camera followed the jog.
        assert fr.stop_reason is None and robots.gr.stop_reason is None
        assert 0.1 < np.abs(_values(fr.correction())).max() < 20.0
    finally:
        client.close()
        server.stop()


def test_a_killed_service_stops_rsi_and_a_restart_resumes_without_a_jump(tmp_path, robots):
    server = _serve(tmp_path, robots)
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        client.wait_for(lambda s: all(link["connected"] for link in s["links"].values()), timeout=15)
        arm(client, timeout=15)
        client.set_input(deadman=True, x=-1.0)
        time.sleep(0.8)
        client.set_input(deadman=True)
        # The camera goes on turning to the tool for a while after the jog: the pose to
        # come back to is the one both robots stand still at before the crash.
        before = _standing_still(client)
    finally:
        client.close()
    assert robots.fr.stop_reason is None and robots.gr.stop_reason is None  # no step while jogging
    # A crash of the web server (SIGKILL): its control process, orphaned, halts the robots
    # and stops RSI cleanly (ramp, then Stop); a controller left without answers (the whole
    # process group killed) stops RSI by its own Timeout. Either way RSI ends, with no step.
    for robot in ("fr", "gr"):
        getattr(robots, robot).timeout = 100
    server.kill()
    for simulator in (robots.fr, robots.gr):
        assert simulator.stopped.wait(10.0), "the controller kept RSI on without answers"
        assert simulator.clean_stop or "RSI execution error - RSI stopped" in (simulator.stop_reason or ""), (
            simulator.stop_reason
        )
    poses = {robot: list(getattr(robots, robot).setpoint().values()) for robot in ("fr", "gr")}
    # The killed service's control process halts, commits and closes its drivers on its
    # own: a restart before its ports are free would start the new sessions against it.
    wait_until(lambda: not _bound(robots.fr_port) and not _bound(robots.gr_port), timeout=20.0)

    # The integrator restarts the service and the KRL programs (a new RSI_ON at that pose).
    server = _serve(tmp_path, robots, poses)
    client = ConsoleSocket(server.ws, token=server.login())
    try:
        after = client.wait_for(lambda s: all(link["connected"] for link in s["links"].values()), timeout=15)
        time.sleep(0.3)
        assert np.abs(_values(robots.fr.correction())).max() < 1e-9
        assert np.abs(_values(robots.gr.correction())).max() < 1e-9
        after = client.state
        for robot in ("fr", "gr"):  # where it stood before the crash (the robot's own lag aside)
            np.testing.assert_allclose(after[robot]["q"], before[robot]["q"], atol=2e-3)
    finally:
        client.close()
        server.stop()


def _standing_still(client: ConsoleSocket, window_s: float = 0.3, timeout_s: float = 15.0) -> dict:
    """The console's state once neither robot's joints moved more than 1e-4 for ``window_s``."""
    began = time.monotonic()
    last = client.state
    still_since = time.monotonic()
    while time.monotonic() - began < timeout_s:
        time.sleep(0.05)
        state = client.state
        moved = max(
            float(np.abs(np.subtract(state[robot]["q"], last[robot]["q"])).max()) for robot in ("fr", "gr")
        )
        if moved > 1e-4:
            last, still_since = state, time.monotonic()
        elif time.monotonic() - still_since >= window_s:
            return state
    raise AssertionError(f"the robots did not stand still within {timeout_s:g} s")


def _accepted_throughout(simulator: RsiRobotSimulator) -> None:
    """What a KR C4 would have said of the whole session: no monitoring stop, every judged
    setpoint within the speed and acceleration limits, no stalled cycle."""
    assert simulator.stop_reason is None, simulator.stop_reason
    figures = setpoint_figures(list(simulator.history), simulator.axes, CYCLE_S)
    assert figures["stalled_cycles"] == 0, figures
    limits = {
        kind: max(
            v for a, v in zip(simulator.axes, simulator.acceleration_limit, strict=True) if a.startswith(kind)
        )
        for kind in {a[0] for a in simulator.axes}
    }
    assert figures["setpoint_accel_max_deg_s2"] <= limits["A"] * 1.02 + 1.0, figures
    if "E" in limits:
        assert figures["setpoint_accel_max_mm_s2"] <= limits["E"] * 1.02 + 1.0, figures


def test_every_motion_and_stop_of_a_session_is_one_the_controllers_accept(tmp_path, robots):
    server = _serve(tmp_path, robots, own_group=True)
    client = ConsoleSocket(server.ws, token=server.login())
    headers = {"Authorization": f"Bearer {server.login()}"}
    first_fr = None
    try:
        client.wait_for(lambda s: all(link["connected"] for link in s["links"].values()), timeout=15)
        first_fr = robots.fr
        # A jog at constant input, then a zoom change while the camera follows.
        arm(client, timeout=15)
        client.set_input(deadman=True, y=1.0)
        time.sleep(1.2)
        client.set_input(deadman=True, y=1.0, zoom=-1.0)
        time.sleep(0.8)
        # The deadman released in mid-motion.
        client.set_input(deadman=False, y=1.0)
        client.wait_for(lambda s: s["halt_reason"] == "deadman released", timeout=5)
        # Stale input in mid-motion: the console stops sending.
        arm(client, timeout=15)
        client.set_input(deadman=True, y=-1.0)
        time.sleep(0.8)
        client.streaming = False
        client.wait_for(lambda s: "input older than" in (s["halt_reason"] or ""), timeout=5)
        client.streaming = True
        # The e-stop button in mid-motion, then its reset.
        arm(client, timeout=15)
        client.set_input(deadman=True, x=-1.0)
        time.sleep(0.8)
        assert httpx.post(server.http + "/api/estop", headers=headers).status_code < 300
        client.wait_for(lambda s: s["mode"] == "estop", timeout=5)
        time.sleep(0.5)
        assert httpx.post(server.http + "/api/estop/reset", headers=headers).status_code < 300
        # The other robot's link lost while the GR moves: the GR ramps down.
        arm(client, timeout=15)
        client.set_input(deadman=True, x=1.0)
        time.sleep(0.8)
        stopped_at = robots.fr.setpoint()
        robots.fr.stop()
        client.wait_for(lambda s: "FR robot link lost" in (s["halt_reason"] or ""), timeout=5)
        time.sleep(0.5)
        robots.start("fr", start=list(stopped_at.values()))
        client.wait_for(lambda s: s["links"]["fr"]["connected"], timeout=5)
        arm(client, timeout=15)
        client.set_input(deadman=True, z=1.0)
        time.sleep(0.5)
    finally:
        client.close()
        # A clean service stop, in mid-motion of the last jog, SIGTERM to the whole process
        # group as systemd sends it: the service runs the stop sequence (its children ignore
        # the signal), both robots ramp to standstill and RSI ends by the Stop flag.
        server.stop_group()
    for simulator in (robots.fr, robots.gr):
        assert simulator.stopped.wait(5.0), "RSI kept running after the service stopped"
        assert simulator.clean_stop, simulator.stop_reason
    for simulator in (first_fr, robots.fr, robots.gr):
        assert simulator is not None
        _accepted_throughout(simulator)
    log = server.log_path.read_text()
    assert "FR: RSI stopped cleanly" in log and "GR: RSI stopped cleanly" in log
    assert "did not answer the stop request" not in log and "killing it" not in log
    assert "leaked" not in log  # the drivers' native objects are released on a clean stop
