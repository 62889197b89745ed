"""The RSI driver against the simulated controller, over UDP on loopback, with the real cell."""

from __future__ import annotations

import itertools
import math
import socket
import time
from collections.abc import Iterator

import numpy as np
import pytest
from support.polling import wait_until

from app.drivers.rsi import RsiConnectionError, RsiDriver, build_rsi_driver
from app.drivers.rsi_mapping import AxisMapping, robot_mapping
from app.drivers.rsi_xml import ARM_AXES, build_robot_packet, parse_sensor_answer
from app.drivers.sim.kr_c4 import CycleRecord, RsiRobotSimulator, simulator_for_cell
from app.kinematics import CellModel

CYCLE_S = 0.004
# Sessions in tests of other things than the link watch survive stalls of a loaded test
# machine; the link-loss test uses the driver's 100 ms.
STALL_PROOF_S = 1.0


@pytest.fixture
def fr(cell: CellModel) -> Iterator[RsiDriver]:
    """The FR's driver on a free loopback port."""
    driver = build_rsi_driver(cell, "fr", "127.0.0.1", 0, link_timeout_s=STALL_PROOF_S).start()
    yield driver
    driver.close()


@pytest.fixture
def gr(cell: CellModel) -> Iterator[RsiDriver]:
    """The GR's driver (9 axes: E1..E3 and A1..A6) on a free loopback port."""
    driver = build_rsi_driver(cell, "gr", "127.0.0.1", 0, link_timeout_s=STALL_PROOF_S).start()
    yield driver
    driver.close()


def _simulator(robot: str, driver: RsiDriver, **options) -> RsiRobotSimulator:
    """The cell's simulated controller; RSI does not stop on late answers unless asked to
    (the test machine's load makes some late; the Timeout has a test of its own)."""
    options.setdefault("timeout", 10**6)
    return simulator_for_cell(robot, driver.address, cycle_s=CYCLE_S, **options)


def _records(simulator: RsiRobotSimulator) -> list[CycleRecord]:
    return list(simulator.history)


def _assert_no_step_above(records: list[CycleRecord], max_step: np.ndarray) -> None:
    """Between answered cycles the correction changes by at most max_step per cycle elapsed."""
    answered = [r for r in records if r.on_time]
    assert len(answered) > 10
    step = max_step + 1e-5  # the datagrams carry 6 decimals
    for before, after in itertools.pairwise(answered):
        cycles = (after.ipoc - before.ipoc) // 4
        change = np.abs(np.subtract(after.correction, before.correction))
        assert (change <= step * cycles).all(), (before, after)


def _axis_order(simulator: RsiRobotSimulator, mapping: AxisMapping) -> list[int]:
    """Index into the simulator's axis order of each model joint."""
    return [simulator.axes.index(a) for a in mapping.axes]


def test_first_answer_is_zero_and_a_large_ipoc_is_echoed(fr: RsiDriver) -> None:
    with _simulator("fr", fr, ipoc_start=2**62) as robot:
        fr.wait_connected(5.0)
        fr.command_positions(fr.read_positions() + 0.2)  # a command right away: still no jump
        wait_until(lambda: robot.cycles > 50)
    records = _records(robot)
    assert records[0].ipoc == 2**62
    assert records[0].correction == (0.0,) * 6  # the zero answer (or, if late, HOLDON's zero)
    assert sum(r.on_time for r in records) > 10  # answers echo the IPOC: they count as on time
    assert fr.ipoc is not None and fr.ipoc > 2**62
    _assert_no_step_above(records, fr.max_step)


def test_the_driver_echoes_the_ipoc_text_verbatim_from_a_raw_controller(fr: RsiDriver) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as controller:
        controller.bind(("127.0.0.1", 0))
        controller.settimeout(2.0)
        pose = dict(zip(ARM_AXES, (0.0, -132.0, 101.0, 0.0, 55.0, 0.0), strict=True))
        datagram = build_robot_packet(0, pose, pose, 0).replace(b"<IPOC>0<", b"<IPOC>04611686018427387904<")
        controller.sendto(datagram, fr.address)
        answer = parse_sensor_answer(controller.recv(4096))
    assert answer.ipoc == "04611686018427387904" and answer.sen_type == "ImFree"
    assert answer.corrections == dict.fromkeys(ARM_AXES, 0.0)
    assert fr.read_positions() == pytest.approx(np.radians([0.0, -132.0, 101.0, 0.0, 55.0, 0.0]))


def test_following_a_trajectory_within_the_speed_limit(fr: RsiDriver, cell: CellModel) -> None:
    mapping = robot_mapping(cell, "fr")
    with _simulator("fr", fr) as robot:
        fr.wait_connected(5.0)
        q0 = fr.read_positions()
        amplitude = np.radians([20.0, 10.0, 10.0, 40.0, 30.0, 90.0])
        start = time.monotonic()
        while (t := time.monotonic() - start) < 1.0:
            fr.command_positions(q0 + amplitude * math.sin(2.0 * t))  # 100 Hz, as the loop does
            time.sleep(0.01)
        fr.command_positions(q0 + np.radians([30.0, 0, 0, 0, 0, 0]))  # a step: ramps, never jumps
        wait_until(lambda: abs(robot.correction()["A1"] - 30.0) < 1e-3, timeout=5.0)
        wait_until(lambda: abs(fr.read_positions()[0] - math.radians(30.0)) < 1e-6)  # AIPos lags
        final = robot.setpoint()
    _assert_no_step_above(_records(robot), fr.max_step)
    assert final["A1"] == pytest.approx(30.0, abs=0.01)  # the robot got there, A1 from 0 to 30°
    assert fr.fault is None and mapping.dof == 6


def test_hold_ramps_to_standstill_within_the_limits_then_stays(fr: RsiDriver) -> None:
    with _simulator("fr", fr) as robot:
        fr.wait_connected(5.0)
        q0 = fr.read_positions()
        for i in range(40):  # moving A6 at 2 rad/s, with its velocity, as the loop commands
            fr.command_positions(q0 + np.array([0, 0, 0, 0, 0, 0.02 * i]), np.array([0, 0, 0, 0, 0, 2.0]))
            time.sleep(0.01)
        fr.hold()
        held_at = robot.cycles
        wait_until(lambda: fr.link_status()["at_rest"], timeout=5.0)
        rested_at = robot.cycles
        wait_until(lambda: robot.cycles > rested_at + 60)
        after_hold = [r for r in _records(robot)[held_at:] if r.on_time]
        rested = [r for r in _records(robot)[rested_at + 2 :] if r.on_time]
    assert robot.stop_reason is None  # the monitoring saw no step: a ramp, not a freeze
    a6 = [r.correction[5] for r in after_hold]
    assert a6[-1] - a6[0] > 1.0  # it ramped down over a distance, not on the spot
    assert np.all(np.diff(a6) >= -1e-6)  # and never back
    assert rested and all(r.correction == rested[0].correction for r in rested)


def test_a_command_beyond_the_joint_limits_is_never_sent(fr: RsiDriver, cell: CellModel) -> None:
    with _simulator("fr", fr) as robot:
        fr.wait_connected(5.0)
        q = fr.read_positions()
        q[1] = cell.fr.upper[1] + 0.01  # A2 past +35°
        fr.command_positions(q)
        assert fr.fault == "FR command refused: A2 outside the joint limits"
        fr.command_positions(np.full(6, np.nan))
        fr.command_positions(fr.read_positions() + 0.1)  # ignored while the fault is latched
        wait_until(lambda: robot.cycles > 50)
        assert all(r.correction == (0.0,) * 6 for r in _records(robot))
        assert fr.link_status()["fault"] == fr.fault and fr.connected
        assert fr.clear_fault() and fr.fault is None
        fr.command_positions(fr.read_positions() + np.radians([1.0, 0, 0, 0, 0, 0]))
        wait_until(lambda: robot.correction()["A1"] > 0.99)


def test_the_correction_limits_are_the_joint_range_around_the_sessions_start(
    fr: RsiDriver, cell: CellModel
) -> None:
    # A session started away from the KRL start pose (PTP $AXIS_ACT_MEAS): A2 at -100°, 32°
    # above the ready pose. The cell file's static AXISCORR (-23° below the ready pose) would
    # refuse A2 = -150°; the session's own limit is the joint range, -155°.
    start = [0.0, -100.0, 101.0, 0.0, 55.0, 0.0]
    with _simulator("fr", fr, start=start) as robot:
        fr.wait_connected(5.0)
        q = fr.read_positions()
        q[1] = math.radians(-150.0)
        fr.command_positions(q)
        wait_until(lambda: abs(robot.setpoint()["A2"] + 150.0) < 1e-3, timeout=5.0)
        assert fr.fault is None and robot.stop_reason is None
        assert robot.correction()["A2"] == pytest.approx(-50.0, abs=1e-3)
        q[1] = cell.fr.lower[1] - 0.01  # past -155°
        fr.command_positions(q)
        assert fr.fault == "FR command refused: A2 outside the joint limits"
        wait_until(lambda: robot.cycles > 100)
    assert min(r.setpoint[1] for r in _records(robot)) >= -150.0 - 1e-3


def test_malformed_and_foreign_packets_are_dropped_and_counted(fr: RsiDriver) -> None:
    with _simulator("fr", fr) as robot:
        fr.wait_connected(5.0)
        q0 = fr.read_positions()
        fr.command_positions(q0 + np.radians([2.0, 0, 0, 0, 0, 0]))
        wait_until(lambda: abs(robot.correction()["A1"] - 2.0) < 1e-6)
        before = robot.cycles
        for datagram in (
            b"garbage",
            b"<Rob><IPOC>1</IPOC></Rob>",
            b"<Sen/>" * 1000,
            build_robot_packet(9, dict.fromkeys(ARM_AXES, math.nan), dict.fromkeys(ARM_AXES, 0.0), 0),
        ):
            robot.send_raw(datagram)  # from the robot's own address
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger:
            stranger.bind(("127.0.0.1", 0))
            stranger.settimeout(0.3)
            far = dict.fromkeys(ARM_AXES, 10.0)
            stranger.sendto(build_robot_packet(7, far, far, 0), fr.address)
            with pytest.raises(TimeoutError):
                stranger.recv(4096)  # never answered
        wait_until(lambda: robot.cycles > before + 30)
        status = fr.link_status()
        assert status["dropped_malformed"] == 4 and status["dropped_foreign"] == 1
        assert fr.read_positions()[1] == pytest.approx(q0[1])  # the stranger's pose was not taken
        assert all(r.correction[0] == pytest.approx(2.0) for r in _records(robot)[before:] if r.on_time)
        assert fr.fault is None and fr.connected


def test_packets_of_an_old_session_are_not_answered(fr: RsiDriver) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as controller:
        controller.bind(("127.0.0.1", 0))
        controller.settimeout(0.3)
        pose = dict.fromkeys(ARM_AXES, 1.0)
        controller.sendto(build_robot_packet(100, pose, pose, delay=12), fr.address)
        with pytest.raises(TimeoutError):
            controller.recv(4096)
    assert fr.link_status()["ignored_old_session"] == 1 and not fr.connected


def _without_delay(ipoc: int, pose: dict[str, float]) -> bytes:
    """A ``<Rob>`` packet as a controller sends it, but without its ``<Delay>`` element."""
    datagram = build_robot_packet(ipoc, pose, pose, 0)
    assert b'<Delay D="0"/>' in datagram
    return datagram.replace(b'<Delay D="0"/>', b"")


def test_a_packet_without_delay_never_starts_a_session(fr: RsiDriver) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as controller:
        controller.bind(("127.0.0.1", 0))
        controller.settimeout(0.3)
        pose = dict.fromkeys(ARM_AXES, 1.0)
        for ipoc in (100, 104, 108):
            controller.sendto(_without_delay(ipoc, pose), fr.address)
            with pytest.raises(TimeoutError):
                controller.recv(4096)  # not answered: it could be an old session's
    status = fr.link_status()
    assert not fr.connected and status["sessions"] == 0 and status["answers"] == 0
    assert status["dropped_malformed"] == 3 and status["last_drop_reason"] == "Delay is missing"
    assert "FR robot not connected" in (fr.fault or "")


def test_a_packet_without_delay_in_a_session_is_dropped_and_keeps_the_start_pose(fr: RsiDriver) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as controller:
        controller.bind(("127.0.0.1", 0))
        controller.settimeout(2.0)
        pose = dict.fromkeys(ARM_AXES, 1.0)
        controller.sendto(build_robot_packet(100, pose, pose, 0), fr.address)
        assert parse_sensor_answer(controller.recv(4096)).ipoc == "100"  # the session is up
        fr.command_positions(fr.read_positions() + np.radians([2.0, 0, 0, 0, 0, 0]))
        ipoc, moving = 100, 0.0
        for _ in range(50):  # a controller's packets a cycle apart (the step scales with it),
            time.sleep(CYCLE_S)  # until the command has reached the answering process
            ipoc += 4
            controller.sendto(build_robot_packet(ipoc, pose, pose, 0), fr.address)
            moving = parse_sensor_answer(controller.recv(4096)).corrections["A1"]
            if moving > 0.0:
                break
        assert moving > 0.0  # the correction ramps toward the command
        elsewhere = dict.fromkeys(ARM_AXES, 30.0)
        controller.settimeout(0.3)
        controller.sendto(_without_delay(ipoc + 4, elsewhere), fr.address)
        with pytest.raises(TimeoutError):
            controller.recv(4096)  # dropped: the robot holds its last correction (HOLDON)
        controller.settimeout(2.0)
        time.sleep(CYCLE_S)
        controller.sendto(build_robot_packet(ipoc + 8, pose, pose, 1), fr.address)
        answer = parse_sensor_answer(controller.recv(4096))
    status = fr.link_status()
    assert answer.ipoc == str(ipoc + 8) and answer.corrections["A1"] >= moving  # the session goes on
    assert status["sessions"] == 1 and status["dropped_malformed"] == 1
    assert fr.start_pose() == pytest.approx([1.0] * 6)  # not the packet without Delay's pose
    assert fr.read_positions() == pytest.approx(np.radians([1.0] * 6))
    assert fr.fault is None and fr.connected


def test_no_packet_means_a_clear_error_and_a_fault(fr: RsiDriver) -> None:
    with pytest.raises(RsiConnectionError, match=f"port {fr.address[1]}"):
        fr.wait_connected(0.2)
    assert fr.fault is not None and "FR robot not connected" in fr.fault
    assert fr.link_status()["connected"] is False


def test_a_silent_robot_loses_the_link_after_100_ms(cell: CellModel) -> None:
    with (
        build_rsi_driver(cell, "gr", "127.0.0.1", 0) as gr,
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as controller,
    ):
        controller.bind(("127.0.0.1", 0))
        controller.settimeout(2.0)
        pose = {**dict.fromkeys(ARM_AXES, 0.0), "E1": 600.0, "E2": 0.0, "E3": 1000.0}
        controller.sendto(build_robot_packet(0, pose, pose, 0), gr.address)
        controller.recv(4096)
        wait_until(lambda: not gr.connected, timeout=2.0)
    assert gr.fault == "GR robot link lost: no RSI packet for 100 ms"
    assert gr.link_status()["connected"] is False


def test_link_lost_then_a_new_session_from_the_new_pose_without_a_jump(cell: CellModel) -> None:
    # 300 ms rather than 100 ms: a stall of the loaded test machine must not end the first
    # session before the robot has moved.
    with build_rsi_driver(cell, "fr", "127.0.0.1", 0, link_timeout_s=0.3) as fr:
        _lose_and_resume(fr)


def _lose_and_resume(fr: RsiDriver) -> None:
    with _simulator("fr", fr) as robot:
        fr.wait_connected(5.0)
        q0 = fr.read_positions()
        fr.command_positions(q0 + np.radians([10.0, 0, 0, 0, 0, 0]))
        wait_until(lambda: abs(robot.correction()["A1"] - 10.0) < 1e-6)
        where = robot.setpoint()
    wait_until(lambda: not fr.connected, timeout=2.0)
    assert fr.fault == "FR robot link lost: no RSI packet for 300 ms"
    fr.command_positions(q0)  # while lost: ignored
    # A new RSI_ON where the robot stands now: its setpoints are the new start pose.
    start = [where[a] for a in ARM_AXES]
    with _simulator("fr", fr, start=start) as robot:
        wait_until(lambda: fr.connected)
        wait_until(lambda: robot.cycles > 30)
        records = _records(robot)
    assert fr.fault is None and fr.link_status()["sessions"] == 2
    assert all(r.correction == (0.0,) * 6 for r in records)  # correction 0: stays put
    assert fr.start_pose() == pytest.approx(start)
    assert fr.read_positions()[0] == pytest.approx(math.radians(10.0), abs=1e-6)


def test_gantry_robot_with_external_axes(gr: RsiDriver, cell: CellModel) -> None:
    mapping = robot_mapping(cell, "gr")
    with _simulator("gr", gr, ipoc_start=2**62) as robot:
        gr.wait_connected(5.0)
        q0 = gr.read_positions()
        assert q0 == pytest.approx(cell.neutral()[cell.gr.q_slice])
        target = q0 + np.array([0.1, -0.05, 0.02, 0.0, 0.1, 0.0, 0.0, 0.0, 0.2])  # [m] and [rad]
        start = time.monotonic()
        while time.monotonic() - start < 0.6:
            gr.command_positions(target)
            time.sleep(0.01)
        wait_until(lambda: abs(robot.correction()["E1"] - 100.0) < 1e-3)
        wait_until(lambda: bool(np.abs(gr.read_positions() - target).max() < 1e-6))  # AIPos lags
        records = _records(robot)
        correction = robot.correction()
    assert records[0].correction == (0.0,) * 9 and robot.external_axes == ("E1", "E2", "E3")
    order = _axis_order(robot, mapping)
    _assert_no_step_above(records, gr.max_step[np.argsort(order)])
    assert correction["E1"] == pytest.approx(100.0, abs=1e-3)  # mm
    assert correction["E2"] == pytest.approx(-50.0, abs=1e-3)
    assert correction["E3"] == pytest.approx(20.0, abs=1e-3)
    assert correction["A2"] == pytest.approx(math.degrees(0.1), abs=1e-3)


def test_the_simulator_keeps_the_last_correction_then_stops_rsi_after_timeout() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sensor:
        sensor.bind(("127.0.0.1", 0))
        sensor.settimeout(2.0)
        start = dict(zip(ARM_AXES, (0.0, -90.0, 90.0, 0.0, 0.0, 0.0), strict=True))
        robot = RsiRobotSimulator(
            sensor.getsockname(),
            start,
            cycle_s=0.012,
            timeout=10,
            corr_min=dict.fromkeys(ARM_AXES, -5.0),
            corr_max=dict.fromkeys(ARM_AXES, 5.0),
        )
        with robot:
            for a1 in (1.0, 2.0, 50.0):  # 50° is clamped to AXISCORR's 5°
                data, address = sensor.recvfrom(4096)
                ipoc = data.split(b"<IPOC>")[1].split(b"</IPOC>")[0].decode()
                sensor.sendto(
                    f'<Sen Type="ImFree"><AK A1="{a1}" A2="0" A3="0" A4="0" A5="0" A6="0"/>'
                    f"<IPOC>{ipoc}</IPOC></Sen>".encode(),
                    address,
                )
            assert robot.stopped.wait(3.0)  # then silence: 10 late answers stop RSI
    records = _records(robot)
    assert robot.stop_reason == (
        f"RSI execution error - RSI stopped: {robot.late_answers} late answers (Ethernet Timeout 10)"
    )
    answered = [i for i, r in enumerate(records) if r.on_time]
    # A starved simulator counts the cycles it could not send as late, as a controller would.
    late = sum(not r.on_time for r in records) + robot.missed_cycles
    assert answered and late == robot.late_answers and robot.late_answers >= 10
    assert all(abs(records[i].correction[0]) <= 5.0 for i in answered)  # AXISCORR clamps 50° to 5°
    held = records[answered[-1]].correction
    assert all(r.correction == held for r in records[answered[-1] :])  # HOLDON=1 keeps it
    assert robot.setpoint()["A1"] == pytest.approx(held[0])


@pytest.mark.slow
def test_the_rsi_robot_command_drives_a_driver(fr: RsiDriver) -> None:
    import subprocess
    import sys

    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "app",
            "rsi-robot",
            "--port",
            str(fr.address[1]),
            "--cycle-ms",
            "12",
            "--ipoc-start",
            str(2**62),
            "--seconds",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert "FR controller sending every 12 ms" in done.stdout
    assert fr.link_status()["sessions"] == 1 and fr.ipoc is not None and fr.ipoc > 2**62
    assert fr.link_status()["cycle_ms"] == pytest.approx(12.0, abs=3.0)


def test_a_robot_cycle_shorter_than_the_drivers_is_a_fault(cell: CellModel) -> None:
    # Set for 12 ms (#IPO) but the controller runs 4 ms: a trajectory sampled for 12 ms would
    # triple the speed.
    with (
        build_rsi_driver(cell, "fr", "127.0.0.1", 0, cycle_s=0.012, link_timeout_s=STALL_PROOF_S) as driver,
        _simulator("fr", driver, speed_limit=None, acceleration_limit=None) as robot,
    ):
        driver.wait_connected(5.0)
        driver.command_positions(driver.read_positions() + np.radians([20.0, 0, 0, 0, 0, 0]))
        wait_until(lambda: driver.fault is not None, timeout=10.0)
        assert driver.fault.startswith("FR RSI cycle is ") and "set for 12 ms" in driver.fault
        wait_until(lambda: driver.link_status()["at_rest"], timeout=5.0)
        time.sleep(0.05)  # the answers in flight reach the controller
        stopped = robot.correction()
        at = robot.cycles
        wait_until(lambda: robot.cycles > at + 100)
        assert robot.correction() == stopped  # ramped down, then at rest


def test_a_burst_of_packets_advances_the_setpoints_one_cycle_each(fr: RsiDriver) -> None:
    # The controller takes each answer as its next cycle's interpolation point: however fast
    # packets come, consecutive answers differ by at most one cycle of the limits.
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as controller:
        controller.bind(("127.0.0.1", 0))
        controller.settimeout(2.0)
        pose = dict(zip(ARM_AXES, (0.0, -132.0, 101.0, 0.0, 55.0, 0.0), strict=True))
        controller.sendto(build_robot_packet(0, pose, pose, 0), fr.address)
        controller.recv(4096)
        fr.command_positions(fr.read_positions() + np.radians([20.0, 0, 0, 0, 0, 0]))
        time.sleep(0.05)  # the command reaches the answering thread
        corrections = []
        for ipoc in [*range(4, 4 * 30, 4), 4 * 500]:  # back to back, then a gap of lost packets
            controller.sendto(build_robot_packet(ipoc, pose, pose, 0), fr.address)
            corrections.append(parse_sensor_answer(controller.recv(4096)).corrections["A1"])
    steps = np.diff([0.0, *corrections])
    assert (steps > 0).all() and steps.max() <= fr.max_step[0] + 1e-5
    accelerations = np.abs(np.diff(steps)) / fr.cycle_s**2
    assert accelerations.max() <= fr.max_acceleration[0] * 1.001 + 2e-6 / fr.cycle_s**2


def test_with_a_robot_host_set_no_other_address_starts_a_session(cell: CellModel) -> None:
    with (
        build_rsi_driver(cell, "fr", "127.0.0.1", 0, robot_host="127.0.0.2") as driver,
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stranger,
    ):
        stranger.bind(("127.0.0.1", 0))
        stranger.settimeout(0.3)
        pose = dict.fromkeys(ARM_AXES, 0.0)
        stranger.sendto(build_robot_packet(0, pose, pose, 0), driver.address)
        with pytest.raises(TimeoutError):
            stranger.recv(4096)
        assert driver.link_status()["dropped_foreign"] == 1 and not driver.connected


def test_an_answer_that_cannot_be_sent_is_counted_not_fatal(fr: RsiDriver) -> None:
    with _simulator("fr", fr) as robot:
        fr.wait_connected(5.0)
        fr._socket = _SendFails(fr._socket)  # the network goes away under the driver
        wait_until(lambda: fr.link_status()["send_errors"] > 5)
        assert fr._thread is not None and fr._thread.is_alive()
        assert robot.late_answers > 0


class _SendFails:
    """A socket whose sends fail, as with the cable pulled."""

    def __init__(self, sock: socket.socket) -> None:
        self._sock = sock

    def sendto(self, *_: object) -> int:
        raise OSError("network is unreachable")

    def __getattr__(self, name: str) -> object:
        return getattr(self._sock, name)


def test_answers_of_another_sentype_count_as_late_and_stop_rsi(cell: CellModel) -> None:
    with (
        build_rsi_driver(cell, "fr", "127.0.0.1", 0, sen_type="Other") as driver,
        _simulator("fr", driver, timeout=20) as robot,
    ):
        assert robot.stopped.wait(5.0)
    assert robot.stop_reason is not None and "late answers (Ethernet Timeout 20)" in robot.stop_reason
    assert robot.late_answers >= 20 and not any(r.on_time for r in robot.history)
    assert robot.refused_answers > 0 and driver.link_status()["answers"] >= robot.refused_answers


def test_a_clean_stop_asked_of_a_controller_gone_silent_ends_once_the_link_is_lost(cell: CellModel) -> None:
    """No packet to answer, no Stop can go out: the wait ends with the link (100 ms), not
    at the end of the clean stop's 2 s, so a service with a robot gone stops at once."""
    driver = build_rsi_driver(cell, "fr", "127.0.0.1", 0).start()
    try:
        with _simulator("fr", driver) as robot:
            driver.wait_connected(5.0)
            wait_until(lambda: robot.cycles > 20)
        start = time.monotonic()
        assert driver.stop_cleanly(2.0) is False
        waited = time.monotonic() - start  # [s]
        assert waited < 1.0, f"waited {waited:.2f} s for a Stop that could not go out"
    finally:
        driver.close()
