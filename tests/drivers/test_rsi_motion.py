"""The motion an RSI driver commands, judged as a KR C4 judges it: the simulated controller
monitors setpoint speed and acceleration and stops RSI on a step, as the real one would."""

from __future__ import annotations

import math
import socket
import time
from collections.abc import Iterator

import numpy as np
import pytest
from support.polling import wait_until

from app.drivers.rsi import RsiDriver, build_rsi_driver
from app.drivers.rsi_xml import ARM_AXES, build_robot_packet, parse_sensor_answer
from app.drivers.setpoint_trajectory import SetpointTrajectory
from app.drivers.sim.kr_c4 import CycleRecord, RsiRobotSimulator, setpoint_figures, simulator_for_cell
from app.kinematics import CellModel

CYCLE_S = 0.004


@pytest.fixture
def gr(cell: CellModel) -> Iterator[RsiDriver]:
    """The GR's driver (gantry E1..E3 and A1..A6), stall-proof link watch."""
    driver = build_rsi_driver(cell, "gr", "127.0.0.1", 0, link_timeout_s=1.0).start()
    yield driver
    driver.close()


def _simulator(robot: str, driver: RsiDriver, **options) -> RsiRobotSimulator:
    options.setdefault("timeout", 10**6)  # the Timeout has tests of its own
    return simulator_for_cell(robot, driver.address, cycle_s=CYCLE_S, **options)


def _drive_like_the_loop(
    driver: RsiDriver, velocity: np.ndarray, seconds: float, period: float = 0.01
) -> None:
    """Command as the control loop does: from its own last command, at its period, with the
    velocity (a constant joystick)."""
    commanded = driver.read_positions()
    next_tick = time.perf_counter()
    end = next_tick + seconds
    while (now := time.perf_counter()) < end:
        commanded = commanded + velocity * period
        driver.command_positions(commanded, velocity)
        next_tick += period
        time.sleep(max(next_tick - now, 0.0))


def _setpoints(
    robot: RsiRobotSimulator, axis: str, since: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The setpoints of ``axis`` per recorded cycle since cycle ``since``, whether each was
    answered on time, and its IPOC [ms] (a starved simulator skips cycles)."""
    records = list(robot.history)[since:]
    i = robot.axes.index(axis)
    return (
        np.array([r.setpoint[i] for r in records]),
        np.array([r.on_time for r in records]),
        np.array([r.ipoc for r in records], dtype=float),
    )


def test_a_staircase_of_setpoints_stops_the_simulated_controller() -> None:
    # What the old driver sent at 30 °/s from a 100 Hz loop: a step, a pause, a step.
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sensor:
        sensor.bind(("127.0.0.1", 0))
        sensor.settimeout(2.0)
        start = dict(zip(ARM_AXES, (0.0, -90.0, 90.0, 0.0, 0.0, 0.0), strict=True))
        robot = RsiRobotSimulator(
            sensor.getsockname(),
            start,
            cycle_s=0.012,
            timeout=10**6,
            speed_limit=dict.fromkeys(ARM_AXES, 156.0),
            acceleration_limit=dict.fromkeys(ARM_AXES, 1000.0),
        )
        a1 = 0.0
        with robot:
            for k in range(40):
                try:
                    data, address = sensor.recvfrom(4096)
                except TimeoutError:
                    break
                if k % 3 != 2:
                    a1 += 0.3  # 75 °/s for a cycle, then 0: a staircase at 30 °/s on average
                ipoc = data.split(b"<IPOC>")[1].split(b"</IPOC>")[0].decode()
                sensor.sendto(
                    f'<Sen Type="ImFree"><AK A1="{a1}" A2="0" A3="0" A4="0" A5="0" A6="0"/>'
                    f"<IPOC>{ipoc}</IPOC></Sen>".encode(),
                    address,
                )
            assert robot.stopped.wait(2.0)
    assert robot.stop_reason is not None
    assert robot.stop_reason.startswith("RSI stopped by acceleration monitoring: A1 setpoint acceleration")


def test_a_constant_jog_gives_smooth_setpoints_at_the_commanded_speed(gr: RsiDriver, cell: CellModel) -> None:
    with _simulator("gr", gr) as robot:
        gr.wait_connected(5.0)
        velocity = np.zeros(cell.gr.dof)
        velocity[0] = 0.3  # gantry x at 300 mm/s
        velocity[3] = math.radians(20.0)  # and A1 at 20 °/s
        start = robot.cycles
        _drive_like_the_loop(gr, velocity, 1.5)
        gr.hold()
        wait_until(lambda: gr.link_status()["at_rest"], timeout=5.0)
        time.sleep(0.05)
        e1, _, ipoc = _setpoints(robot, "E1", start)
        a1, _, _ = _setpoints(robot, "A1", start)
    assert robot.stop_reason is None
    assert (robot.max_setpoint_acceleration <= robot.acceleration_limit * 1.02 + 0.2).all()
    cycles = np.diff(ipoc) / (CYCLE_S * 1e3)
    speed = np.diff(e1) / (cycles * CYCLE_S)  # [mm/s]
    steady = np.flatnonzero(speed > 0.9 * 300.0)
    assert steady.size > 200
    # Steady motion: past the start's catching up (the reference starts one tick ahead)
    # and away from the final ramp.
    window = slice(steady[0] + 100, steady[-1] - 25)
    # No stalled cycle (judged as a KR C4 sees the steps: of on-time answers a cycle apart).
    records = list(robot.history)[start:][window.start : window.stop + 1]
    assert setpoint_figures(records, robot.axes, CYCLE_S)["stalled_cycles"] == 0
    # The commanded speed over the whole steady window, not v·(10 ms / lag).
    elapsed = (ipoc[window.stop] - ipoc[window.start]) / 1e3
    assert (e1[window.stop] - e1[window.start]) / elapsed == pytest.approx(300.0, rel=0.02)
    assert (a1[window.stop] - a1[window.start]) / elapsed == pytest.approx(20.0, rel=0.02)


def test_every_stop_of_a_moving_robot_is_a_ramp(gr: RsiDriver, cell: CellModel) -> None:
    velocity = np.zeros(cell.gr.dof)
    velocity[1] = 0.5  # gantry y at 500 mm/s
    with _simulator("gr", gr) as robot:
        gr.wait_connected(5.0)
        for stop in ("hold", "refused command", "stale command"):
            _drive_like_the_loop(gr, velocity, 0.4)
            if stop == "hold":
                gr.hold()
            elif stop == "refused command":
                gr.command_positions(np.full(cell.gr.dof, np.nan))
                assert gr.fault == "GR command refused: not 9 finite joint positions"
            # "stale command": nothing more comes; the setpoints ramp down by themselves
            wait_until(lambda: gr.link_status()["at_rest"], timeout=5.0)
            assert robot.stop_reason is None, stop
            assert gr.clear_fault()
            velocity = -velocity
    assert (robot.max_setpoint_acceleration <= robot.acceleration_limit * 1.02 + 0.2).all()


def test_the_speed_scale_slows_every_axis(cell: CellModel) -> None:
    with (
        build_rsi_driver(cell, "gr", "127.0.0.1", 0, link_timeout_s=1.0, speed_scale=0.1) as gr,
        _simulator("gr", gr) as robot,
    ):
        gr.wait_connected(5.0)
        velocity = np.zeros(cell.gr.dof)
        velocity[0] = 0.6  # the full gantry speed asked for
        _drive_like_the_loop(gr, velocity, 0.5)
        gr.hold()
        wait_until(lambda: gr.link_status()["at_rest"], timeout=5.0)
    i = robot.axes.index("E1")
    assert robot.stop_reason is None
    assert robot.max_setpoint_speed[i] == pytest.approx(60.0, rel=0.02)  # 10 % of 600 mm/s


def test_a_clean_stop_ramps_down_then_answers_stop(cell: CellModel) -> None:
    gr = build_rsi_driver(cell, "gr", "127.0.0.1", 0, link_timeout_s=1.0).start()
    with _simulator("gr", gr) as robot:
        gr.wait_connected(5.0)
        velocity = np.zeros(cell.gr.dof)
        velocity[2] = 0.4
        _drive_like_the_loop(gr, velocity, 0.3)
        assert gr.close() is True  # moving at 400 mm/s when asked to stop
        assert robot.stopped.wait(2.0)
    assert robot.clean_stop and robot.stop_reason is None
    e3, _, _ = _setpoints(robot, "E3")
    # At rest when Stop came: the last step of the ramp is under 1 mm/s.
    assert abs(robot.setpoint()["E3"] - e3[-1]) / CYCLE_S < 1.0


def _controller() -> socket.socket:
    controller = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    controller.bind(("127.0.0.1", 0))
    controller.settimeout(0.5)
    return controller


FR_POSE = dict(zip(ARM_AXES, (0.0, -132.0, 101.0, 0.0, 55.0, 0.0), strict=True))


def test_a_session_with_a_delay_count_starts_once_the_link_was_quiet(cell: CellModel) -> None:
    # Timeout 10 at 4 ms: an unanswered session is dead after 40 ms; quiet for 60 ms, any
    # packet starts a session (a controller that keeps its Delay count across RSI_ON).
    with build_rsi_driver(cell, "fr", "127.0.0.1", 0, rsi_timeout=10) as fr, _controller() as controller:
        controller.sendto(build_robot_packet(100, FR_POSE, FR_POSE, delay=7), fr.address)
        with pytest.raises(TimeoutError):
            controller.recv(4096)  # maybe the last session's: not answered
        assert "Delay 7" in (fr.link_status()["session_refused"] or "")
        time.sleep(0.1)
        controller.sendto(build_robot_packet(500, FR_POSE, FR_POSE, delay=7), fr.address)
        answer = parse_sensor_answer(controller.recv(4096))
    assert answer.ipoc == "500" and answer.corrections == dict.fromkeys(ARM_AXES, 0.0)
    assert fr.link_status()["sessions"] == 1 and fr.link_status()["session_refused"] is None


def test_a_start_pose_outside_the_joint_range_never_starts_a_session(cell: CellModel) -> None:
    with build_rsi_driver(cell, "fr", "127.0.0.1", 0) as fr, _controller() as controller:
        pose = {**FR_POSE, "A1": 99999.0}
        controller.sendto(build_robot_packet(0, pose, pose, delay=0), fr.address)
        with pytest.raises(TimeoutError):
            controller.recv(4096)
        assert not fr.connected
        assert fr.link_status()["session_refused"].startswith("start pose A1 = 99999 is outside")


def test_ipoc_backwards_implausible_poses_and_duplicates_are_faults_or_drops(cell: CellModel) -> None:
    with build_rsi_driver(cell, "fr", "127.0.0.1", 0, link_timeout_s=1.0) as fr, _controller() as controller:
        controller.sendto(build_robot_packet(1000, FR_POSE, FR_POSE, 0), fr.address)
        controller.recv(4096)
        time.sleep(CYCLE_S)
        controller.sendto(build_robot_packet(1000, FR_POSE, FR_POSE, 0), fr.address)
        with pytest.raises(TimeoutError):
            controller.recv(4096)  # a duplicate: not answered again
        status = fr.link_status()
        assert status["last_drop_reason"] == "duplicate IPOC 1000" and fr.fault is None
        assert status["dropped_duplicate"] == 1 and status["dropped_malformed"] == 0
        far = {**FR_POSE, "A1": 99999.0}
        controller.sendto(build_robot_packet(1004, far, FR_POSE, 0), fr.address)
        answer = parse_sensor_answer(controller.recv(4096))  # answered: the setpoints ramp down
        assert answer.corrections == dict.fromkeys(ARM_AXES, 0.0)
        assert fr.fault == ("FR implausible measurement: A1 = 99999 is outside the joint range [-185, 185]")
        assert fr.read_positions()[0] == pytest.approx(0.0)  # not taken as data
        assert fr.link_status()["last_drop_reason"].startswith("implausible measurement: A1")
        assert fr.clear_fault()
        lagging = {**FR_POSE, "A1": 100.0}  # in range, but 100° behind its setpoint of 0°
        controller.sendto(build_robot_packet(1008, lagging, FR_POSE, 0), fr.address)
        controller.recv(4096)
        assert fr.fault == (
            "FR implausible measurement: A1 is +100 from its setpoint, more than 79 in 0.5 s at full speed"
        )
        assert fr.clear_fault()
        controller.sendto(build_robot_packet(996, FR_POSE, FR_POSE, 0), fr.address)
        with pytest.raises(TimeoutError):
            controller.recv(4096)
        assert fr.fault == "FR RSI IPOC ran backwards (1008 to 996)"
        assert fr.link_status()["last_drop_reason"] == "IPOC ran backwards from 1008 to 996"


def _records_of(a1: list[float], on_time: list[bool] | None = None) -> list[CycleRecord]:
    on_time = on_time or [True] * len(a1)
    return [
        CycleRecord(4 * k, ok, (0.0,) * 6, (a, -90.0, 90.0, 0.0, 0.0, 0.0))
        for k, (a, ok) in enumerate(zip(a1, on_time, strict=True))
    ]


def test_the_setpoint_figures_find_a_staircase_and_pass_a_smooth_reversal() -> None:
    staircase = np.cumsum([0.3 if k % 3 != 2 else 0.0 for k in range(60)]).tolist()
    figures = setpoint_figures(_records_of(staircase), ARM_AXES, CYCLE_S)
    assert figures["stalled_cycles"] >= 15
    assert figures["setpoint_accel_max_deg_s2"] == pytest.approx(0.3 / CYCLE_S**2)
    t = np.arange(200) * CYCLE_S
    reversal = (10.0 * np.sin(2 * math.pi * t)).tolist()  # through zero speed, smoothly
    smooth = setpoint_figures(_records_of(reversal), ARM_AXES, CYCLE_S)
    assert smooth["stalled_cycles"] == 0
    assert smooth["setpoint_accel_max_deg_s2"] == pytest.approx(10.0 * (2 * math.pi) ** 2, rel=0.01)
    # A late cycle (HOLDON repeated the correction) is no stall of the sensor's.
    held = [k % 3 != 1 for k in range(60)]
    assert setpoint_figures(_records_of(staircase, held), ARM_AXES, CYCLE_S)["stalled_cycles"] == 0


@pytest.mark.parametrize(
    ("speed", "acceleration", "jerk", "documented"),
    [(156.0, 1000.0, 10000.0, 19.97), (600.0, 2000.0, 20000.0, 120.0)],  # docs/rsi.md: A1..A3, gantry
)
def test_a_stop_from_full_speed_stays_within_its_documented_distance(
    speed: float, acceleration: float, jerk: float, documented: float
) -> None:
    one = np.ones(1)
    trajectory = SetpointTrajectory(
        CYCLE_S, one * speed, one * acceleration, one * jerk, one * -1e6, one * 1e6
    )
    trajectory.reset(np.zeros(1))
    trajectory.velocity = one * speed  # at full speed, not accelerating
    bound = float(trajectory.stopping_distance()[0])
    steps = 0
    while not trajectory.at_rest:
        trajectory.stop()
        steps += 1
        assert steps < 10_000
    travelled = float(trajectory.position[0])
    assert bound == pytest.approx(documented, abs=0.05)
    assert travelled == pytest.approx(bound, rel=2e-3)  # Ruckig's stop is the time-optimal one


def test_a_state_ruckig_cannot_synchronise_is_planned_per_axis_never_an_exception() -> None:
    """The state CI met (a hair from the target, 86°/s² still to take out): Ruckig's time
    synchronisation raises there, which once ended the RSI answering thread."""
    limits = np.array([156.0, 156.0, 156.0, 330.0, 330.0, 615.0])  # [deg/s] the FR's, as in that run
    trajectory = SetpointTrajectory(CYCLE_S, limits, np.full(6, 1000.0), np.full(6, 10000.0), -1e6, 1e6)
    trajectory.reset(np.zeros(6))
    # [deg], [deg/s], [deg/s²] relative to the target, as Ruckig's error message printed them
    trajectory.position = np.array(
        [
            -0.001057809303262047,
            0.00105798332057816,
            0.001057983502889215,
            0.001057804064836113,
            0.001057805849448812,
            0.001057804206468269,
        ]
    )
    trajectory.velocity = np.array(
        [
            0.3692683912871557,
            -0.3693090016433991,
            -0.369308999134866,
            -0.3692669538260077,
            -0.3692674202414787,
            -0.3692669534390342,
        ]
    )
    trajectory.acceleration = np.array(
        [
            -85.93816969081848,
            85.94289382025211,
            85.94289352844298,
            85.93800247117927,
            85.93805672923871,
            85.93800242616265,
        ]
    )
    start = np.abs(trajectory.position)
    before = trajectory.velocity.copy()
    setpoint = trajectory.track(np.zeros(6), np.zeros(6))
    assert trajectory.errors == 0 and trajectory.unsynchronised == 1
    assert np.all(np.abs(setpoint) < start), "on toward the target"
    assert np.all(np.abs(trajectory.velocity - before) <= 1000.0 * CYCLE_S + 1e-9), (
        "within the acceleration limit"
    )
    for _ in range(50):
        trajectory.track(np.zeros(6), np.zeros(6))
    assert trajectory.errors == 0 and np.allclose(trajectory.position, 0.0, atol=1e-6)
