"""``learning-camera bench rsi``: the RSI links against simulated KR C4s (the served cell, or the drivers).

``--level service`` (the default) measures the RSI links end to end: the service
(``learning-camera serve`` in a process of its own on a loopback port, both drivers on
``rsi``, as a cell runs it) against two simulated controllers (``rsi-robot``: the FR with 6
axes, the GR with 6 plus its gantry as E1..E3) in a child process, while a console client,
logged in over the REST API, streams joystick input at 50 Hz over the websocket with the
deadman held (the GR jogged around a circle, the zoom corrected now and then) for
``--seconds``. Measured per link on the robot's side, as a controller sees it: packets
sent, the answer time from the send of a ``<Rob>`` packet to the arrival of its ``<Sen>``
answer (p50, p99, max; late answers included), late answers (no answer before the next
cycle, with the cycles the simulator itself was too starved to send counted late as a
controller would, and shown apart) and the longest run of them; the driver's own figures
from the state's ``links`` beside them; the 1-minute load average before and after.

``--level driver`` measures the drivers alone in this process: each answering from its own
thread (``--answer thread``) or from a process of its own (``--answer process``,
:mod:`app.drivers.rsi_process`), and a control thread at ``--control-rate`` that commands both a
synthetic trajectory (every joint on a slow sine within its limits) after doing the work of
a real control step (``--work step``: one step of a second, simulated cell, pinocchio and
numpy holding the GIL as the live loop does; ``idle``: none). The simulated controllers run
in a child process, as the real ones run on their own machines, and say what the robot
sees: late answers (not back before the next cycle) and the round trip. Measured per link:
packets, the driver's answer time from the kernel's receive timestamp to the send (p50,
p99, max), its late answers (above half the cycle) and the longest run of them, and the
robot side's late answers and round trip.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import json
import math
import multiprocessing
import os
import sys
import threading
import time
from typing import TYPE_CHECKING

import numpy as np

from app.bench.timing import percentiles_ms
from app.scheduling.realtime import take_realtime_priority

if TYPE_CHECKING:
    from app.drivers.rsi import RsiDriver
    from app.drivers.rsi_process import RsiDriverProcess


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of this benchmark."""
    parser.add_argument(
        "--level",
        choices=("service", "driver"),
        default="service",
        help="service (default): the served cell end to end, with a console "
        "streaming input; driver: the drivers alone under a control load",
    )
    parser.add_argument("--seconds", type=float, default=20.0, help="measured time")
    parser.add_argument("--cycle-ms", type=int, choices=(4, 12), default=4, help="RSI cycle")
    parser.add_argument(
        "--realtime-priority",
        type=int,
        default=0,
        help="SCHED_FIFO priority of the answering threads (service: "
        "LCP_RSI_REALTIME_PRIORITY) and of the simulated controllers "
        "(needs CAP_SYS_NICE)",
    )
    service = parser.add_argument_group("--level service")
    service.add_argument(
        "--control-cpu", type=int, default=None, help="LCP_CONTROL_CPU of the served loop (default: unpinned)"
    )
    service.add_argument(
        "--rsi-cpu",
        type=int,
        default=None,
        help="LCP_RSI_CPU of the answering processes (default: the service's)",
    )
    service.add_argument(
        "--control-rate",
        type=float,
        default=None,
        help="control rate [Hz] (service: LCP_CONTROL_RATE_HZ, default the service's; driver: default 100)",
    )
    service.add_argument(
        "--link-timeout-ms",
        type=float,
        default=1000.0,
        help="LCP_RSI_LINK_TIMEOUT_MS: 1000 so that a stall of a shared machine "
        "shows as late answers instead of ending the session (the "
        "service's default is 100)",
    )
    driver = parser.add_argument_group("--level driver")
    driver.add_argument("--robots", nargs="+", choices=("fr", "gr"), default=["fr", "gr"])
    driver.add_argument(
        "--work",
        choices=("step", "idle"),
        default="step",
        help="what the control thread computes each tick besides commanding",
    )
    driver.add_argument(
        "--switch-interval-ms",
        type=float,
        default=None,
        help="sys.setswitchinterval for this process (Python's default: 5 ms)",
    )
    driver.add_argument(
        "--answer",
        choices=("thread", "process"),
        default="thread",
        help="where the drivers answer: a thread of this process, or a process each",
    )


def _controllers(addresses: dict[str, tuple[str, int]], cycle_s: float, priority: int, connection) -> None:
    """Child process: one simulated controller per driver until told to stop; report back.

    ``priority`` > 0 runs them with SCHED_FIFO (their threads inherit it), as real
    controllers run on real-time machines of their own.
    """
    from app.drivers.sim.kr_c4 import setpoint_figures, simulator_for_cell

    if priority > 0:
        take_realtime_priority(priority)  # where allowed; else the controllers run normally

    simulators = {
        robot: simulator_for_cell(robot, address, cycle_s=cycle_s, timeout=10**9)
        for robot, address in addresses.items()
    }
    for simulator in simulators.values():
        simulator.start()
    connection.recv()  # "stop"
    report = {}
    for robot, simulator in simulators.items():
        simulator.stop()
        round_trip = percentiles_ms(list(simulator.round_trip_ns) or [0])
        report[robot] = {
            "robot_cycles": simulator.cycles,
            "robot_late_answers": simulator.late_answers,
            "robot_max_consecutive_late": simulator.max_consecutive_late,
            "robot_missed_cycles": simulator.missed_cycles,
            "round_trip_p50_ms": round_trip["p50"],
            "round_trip_p99_ms": round_trip["p99"],
            "robot_stop_reason": simulator.stop_reason,
            **setpoint_figures(list(simulator.history), simulator.axes, cycle_s),
        }
    connection.send(report)


def _trajectory(
    lower: np.ndarray, upper: np.ndarray, q0: np.ndarray, t: float
) -> tuple[np.ndarray, np.ndarray]:
    """Each joint on its own slow sine around ``q0``, well inside its limits: positions and
    velocities, as the loop commands them."""
    reach = 0.2 * np.minimum(q0 - lower, upper - q0)
    phases = np.arange(q0.size)
    omega = 2.0 * math.pi * 0.25
    return (q0 + reach * np.sin(omega * t + phases), reach * omega * np.cos(omega * t + phases))


def run(args: argparse.Namespace) -> int:
    """Run the chosen level for ``args.seconds``; print the figures (JSON with ``--json``)."""
    if args.level == "service":
        return _run_service(args)
    return _run_driver(args)


def _run_driver(args: argparse.Namespace) -> int:
    """Run the drivers against simulated controllers for ``args.seconds``; print the figures."""
    from app.control import CellController
    from app.drivers.rsi import build_rsi_driver
    from app.drivers.rsi_mapping import robot_mapping
    from app.drivers.simulated_servo import simulated_drivers
    from app.kinematics import CellModel, load_cell_description

    if args.switch_interval_ms is not None:
        sys.setswitchinterval(args.switch_interval_ms / 1000.0)
    cycle_s = args.cycle_ms / 1000.0
    control_rate = args.control_rate if args.control_rate is not None else 100.0
    load_before = os.getloadavg()[0]
    cell = CellModel(load_cell_description())
    window = int(args.seconds / cycle_s * 1.5) + 1000
    if args.answer == "process":
        from app.drivers.rsi_process import build_rsi_driver_process

        drivers: dict[str, RsiDriver | RsiDriverProcess] = {
            robot: build_rsi_driver_process(
                cell,
                robot,
                "127.0.0.1",
                0,
                cycle_s=cycle_s,
                latency_window=window,
                realtime_priority=args.realtime_priority,
            )
            for robot in args.robots
        }
    else:
        drivers = {
            robot: build_rsi_driver(
                cell,
                robot,
                "127.0.0.1",
                0,
                cycle_s=cycle_s,
                latency_window=window,
                realtime_priority=args.realtime_priority,
            ).start()
            for robot in args.robots
        }
    parent, child = multiprocessing.get_context("spawn").Pipe()
    controllers = multiprocessing.get_context("spawn").Process(
        target=_controllers,
        args=({r: d.address for r, d in drivers.items()}, cycle_s, args.realtime_priority, child),
    )
    controllers.start()
    for driver in drivers.values():
        driver.wait_connected(30.0)  # the child imports pinocchio first

    work_cell = CellModel(load_cell_description())
    period = 1.0 / control_rate
    controller = CellController(work_cell, *simulated_drivers(work_cell, period), period)
    indices = {"fr": cell.fr, "gr": cell.gr}
    origins = {robot: d.read_positions() for robot, d in drivers.items()}
    stop = threading.Event()
    step_ns: list[int] = []
    # The gantry's commanded path [mm]: its commanded speed integrated over the ticks' real
    # intervals, against which the setpoints' path gives the effective speed.
    commanded_path_mm = [0.0]
    gantry = [i for i, axis in enumerate(robot_mapping(cell, "gr").axes) if axis.startswith("E")]

    def control() -> None:
        start = time.perf_counter()
        tick = 0
        previous_t, previous_speed = 0.0, 0.0
        while not stop.is_set():
            begin = time.perf_counter_ns()
            if args.work == "step":
                controller.step(np.array([0.02, 0.0, 0.0, 0.0]), 1.0)
            t = time.perf_counter() - start
            for robot, driver in drivers.items():
                index = indices[robot]
                q, velocity = _trajectory(index.lower, index.upper, origins[robot], t)
                driver.command_positions(q, velocity)
                if robot == "gr":
                    speed = float(np.abs(velocity[gantry]).sum()) * 1000.0
                    commanded_path_mm[0] += previous_speed * (t - previous_t)
                    previous_t, previous_speed = t, speed
            step_ns.append(time.perf_counter_ns() - begin)
            tick += 1
            time.sleep(max(start + tick * period - time.perf_counter(), 0.0))

    thread = threading.Thread(target=control, name="bench-control", daemon=True)
    thread.start()
    time.sleep(args.seconds)
    stop.set()
    thread.join()
    statuses = {robot: d.link_status() for robot, d in drivers.items()}
    parent.send("stop")
    robot_side = parent.recv()
    controllers.join(timeout=10)
    for driver in drivers.values():
        driver.close()

    links = []
    for robot, status in statuses.items():
        links.append(
            {
                "robot": robot,
                "packets": status["packets"],
                "answer_p50_ms": status["answer_p50_ms"],
                "answer_p99_ms": status["answer_p99_ms"],
                "answer_max_ms": status["answer_max_ms"],
                "late_answers": status["late_answers"],
                "late_ratio": status["late_answers"] / max(status["answers"], 1),
                "max_consecutive_late": status["max_consecutive_late"],
                "sessions": status["sessions"],
                "faults": status["fault"],
                **robot_side[robot],
            }
        )
        if robot == "gr" and links[-1].get("setpoint_path_mm"):
            # Effective against commanded gantry speed: the setpoints' path over the
            # commanded one (1.0: the speed commanded; the old driver's lag made it ~0.5).
            links[-1]["gantry_speed_ratio"] = links[-1]["setpoint_path_mm"] / max(commanded_path_mm[0], 1e-9)
    step = percentiles_ms(step_ns)
    figures = {
        "level": "driver",
        "cycle_ms": args.cycle_ms,
        "seconds": args.seconds,
        "load": [load_before, os.getloadavg()[0]],
        "control_rate_hz": control_rate,
        "work": args.work,
        "answer": args.answer,
        "control_tick_p50_ms": step["p50"],
        "control_tick_p99_ms": step["p99"],
        "switch_interval_ms": sys.getswitchinterval() * 1000.0,
        "realtime": all(s["realtime"] for s in statuses.values()),
        "load_average": list(os.getloadavg()),
        "links": links,
    }
    if args.json:
        print(json.dumps(figures))
        return 0
    print(
        f"RSI at {args.cycle_ms} ms for {args.seconds:g} s, answering in a {args.answer}, "
        f"control at {control_rate:g} Hz "
        f"({args.work}: tick p50 {step['p50']:.2f} ms, p99 {step['p99']:.2f} ms), "
        f"switch interval {figures['switch_interval_ms']:g} ms, load {figures['load_average']}"
    )
    for link in links:
        print(
            f"  {link['robot']}: {link['packets']} packets, answer p50 {link['answer_p50_ms']:.3f} ms "
            f"p99 {link['answer_p99_ms']:.3f} ms max {link['answer_max_ms']:.3f} ms, "
            f"late {link['late_answers']} ({100 * link['late_ratio']:.3f} %), "
            f"max in a row {link['max_consecutive_late']}; robot side: late "
            f"{link['robot_late_answers']} (max in a row {link['robot_max_consecutive_late']}), "
            f"round trip p99 {link['round_trip_p99_ms']:.3f} ms"
        )
    return 0


# -- --level service -------------------------------------------------------------------------
def _udp_port_bound(port: int) -> bool:
    """Whether something (the service's driver) has bound UDP ``port`` on loopback."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return True
        return False


def _free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _cell_controllers(ports: dict[str, int], cycle_s: float, priority: int, connection) -> None:
    """Child process: the cell's two controllers, each starting RSI once the service has
    bound its port (as an operator starts the KRL program once the service runs); then
    ``"window"`` starts counting, ``"stop"`` stops and reports the window's figures."""
    from app.drivers.sim.kr_c4 import setpoint_figures, simulator_for_cell

    if priority > 0:
        take_realtime_priority(priority)  # where allowed; else the controllers run normally
    simulators = {
        robot: simulator_for_cell(robot, ("127.0.0.1", port), cycle_s=cycle_s, timeout=10**9)
        for robot, port in ports.items()
    }
    waiting = dict(simulators)
    deadline = time.monotonic() + 120.0
    while waiting and time.monotonic() < deadline:
        for robot in list(waiting):
            if _udp_port_bound(ports[robot]):
                waiting.pop(robot).start()
        time.sleep(0.01)
    connection.send(sorted(waiting))  # the robots whose port was never bound
    while (message := connection.recv()) != "stop":
        if message == "window":
            for simulator in simulators.values():
                simulator.start_window()
            connection.send("counting")
    report = {}
    for robot, simulator in simulators.items():
        simulator.stop()
        window = simulator.window
        report[robot] = (
            None
            if window is None
            else {
                "cycles": window.cycles,
                "late": window.late,
                "missed": window.missed,
                "max_consecutive_late": window.max_consecutive_late,
                "answer_ns": window.answer_ns,
                "refused_answers": simulator.refused_answers,
                "stop_reason": simulator.stop_reason,
                **setpoint_figures(simulator.window_records(), simulator.axes, simulator.cycle_s),
            }
        )
    connection.send(report)


def _arm(client, timeout: float = 30.0) -> dict:
    """Release then press the deadman, as an operator does, until the state says running."""
    client.set_input(deadman=False)
    client.wait_for(lambda s: s["halt_reason"] == "deadman released", timeout=timeout)
    time.sleep(0.1)
    client.set_input(deadman=True)
    return client.wait_for(lambda s: s["mode"] == "running", timeout=timeout)


def _link_figures(robot: str, window: dict, driver_link: dict) -> dict:
    """One link's figures: the robot side's window, the driver's own beside them."""
    answers_ms = np.asarray(window["answer_ns"], dtype=float) / 1e6
    cycles = window["cycles"] + window["missed"]
    return {
        "robot": robot,
        "packets": window["cycles"],
        "answer_p50_ms": float(np.percentile(answers_ms, 50)) if answers_ms.size else None,
        "answer_p99_ms": float(np.percentile(answers_ms, 99)) if answers_ms.size else None,
        "answer_max_ms": float(answers_ms.max()) if answers_ms.size else None,
        "answers": int(answers_ms.size),
        "late_answers": window["late"],
        "late_ratio": window["late"] / max(cycles, 1),
        "max_consecutive_late": window["max_consecutive_late"],
        "robot_missed_cycles": window["missed"],
        "refused_answers": window["refused_answers"],
        "robot_stop_reason": window["stop_reason"],
        **{
            key: value
            for key, value in window.items()
            if key.startswith("setpoint_") or key == "stalled_cycles"
        },
        "driver_session_late_answers": driver_link.get("late_answers"),
        "driver_answer_p99_ms": driver_link.get("answer_p99_ms"),
        "driver_sessions": driver_link.get("sessions"),
        "driver_fault": driver_link.get("fault"),
    }


def _run_service(args: argparse.Namespace) -> int:
    """Serve the cell on RSI against simulated controllers, a console streaming input."""
    import tempfile
    from pathlib import Path

    from app.bench.console_client import ConsoleClient
    from app.bench.server_process import start_server

    cycle_s = args.cycle_ms / 1000.0
    ports = {"fr": _free_udp_port(), "gr": _free_udp_port()}
    while ports["gr"] == ports["fr"]:
        ports["gr"] = _free_udp_port()
    environment = {
        "LCP_FR_DRIVER": "rsi",
        "LCP_GR_DRIVER": "rsi",
        "LCP_RSI_HOST": "127.0.0.1",
        "LCP_FR_RSI_PORT": str(ports["fr"]),
        "LCP_GR_RSI_PORT": str(ports["gr"]),
        "LCP_RSI_CYCLE_MS": str(args.cycle_ms),
        "LCP_RSI_LINK_TIMEOUT_MS": f"{args.link_timeout_ms:g}",
        "LCP_RSI_REALTIME_PRIORITY": str(args.realtime_priority),
        "LCP_RSI_CONNECT_TIMEOUT_S": "30",  # the controllers' child imports the cell model first
    }
    for name, value in (
        ("LCP_CONTROL_CPU", args.control_cpu),
        ("LCP_RSI_CPU", args.rsi_cpu),
        ("LCP_CONTROL_RATE_HZ", args.control_rate),
    ):
        if value is not None:
            environment[name] = f"{value:g}" if isinstance(value, float) else str(value)
    load_before = os.getloadavg()[0]
    context = multiprocessing.get_context("spawn")
    parent, child = context.Pipe()
    controllers = context.Process(
        target=_cell_controllers, args=(ports, cycle_s, args.realtime_priority, child), daemon=True
    )
    controllers.start()
    with tempfile.TemporaryDirectory() as folder:
        server = start_server(Path(folder) / "data", timeout=120.0, environment=environment)
        try:
            never_bound = parent.recv()
            if never_bound:
                raise RuntimeError(f"the service never bound the RSI ports of {never_bound}")
            operator = ConsoleClient(server.ws, token=server.login())
            try:
                operator.wait_for(
                    lambda s: all(link["connected"] for link in s["links"].values()), timeout=30.0
                )
                _arm(operator)
                time.sleep(1.0)  # the first corrections ramp in before the window
                parent.send("window")
                parent.recv()
                first = len(operator.states)
                start = time.monotonic()
                while (elapsed := time.monotonic() - start) < args.seconds:
                    phase = 2 * math.pi * elapsed / 8.0
                    zoom = -1.0 if int(elapsed) % 6 == 0 else (1.0 if int(elapsed) % 6 == 3 else 0.0)
                    operator.set_input(
                        deadman=True, x=0.4 * math.cos(phase), y=0.4 * math.sin(phase), zoom=zoom
                    )
                    time.sleep(0.02)
                parent.send("stop")
                robot_side = parent.recv()
                state = operator.state
                window_states = operator.states[max(first - 1, 0) :]  # a halt at its start too
                halt_reasons = [
                    b.get("halt_reason")
                    for a, b in itertools.pairwise(window_states)
                    if a.get("mode") != "halted" and b.get("mode") == "halted"
                ]
            finally:
                operator.close()
        finally:
            server.stop()
            with contextlib.suppress(OSError):
                parent.send("stop")
            controllers.join(timeout=10)
            if controllers.is_alive():
                controllers.terminate()
    load_after = os.getloadavg()[0]
    links = [_link_figures(robot, robot_side[robot], state["links"].get(robot, {})) for robot in ("fr", "gr")]
    figures = {
        "level": "service",
        "cycle_ms": args.cycle_ms,
        "seconds": args.seconds,
        "load": [load_before, load_after],
        "realtime_priority": args.realtime_priority,
        "control_cpu": args.control_cpu,
        "link_timeout_ms": args.link_timeout_ms,
        "mode_at_end": state["mode"],
        "halt_reason": state["halt_reason"],
        "halts": len(halt_reasons),
        "halt_reasons": sorted({str(reason) for reason in halt_reasons}),  # why the loop halted
        "links": links,
    }
    if args.json:
        print(json.dumps(figures))
        return 0
    print(
        f"RSI at {args.cycle_ms} ms for {args.seconds:g} s, the service against two simulated "
        f"controllers, a console streaming at 50 Hz; load {load_before:.2f} -> {load_after:.2f}; "
        f"mode at the end: {state['mode']} ({state['halt_reason']})"
    )
    for link in links:

        def ms(value: float | None) -> str:
            return "n/a" if value is None else f"{value:.3f}"

        print(
            f"  {link['robot']}: {link['packets']} packets, answer p50 {ms(link['answer_p50_ms'])} ms "
            f"p99 {ms(link['answer_p99_ms'])} ms max {ms(link['answer_max_ms'])} ms, late "
            f"{link['late_answers']} ({100 * link['late_ratio']:.3f} %, of which the simulator "
            f"missed {link['robot_missed_cycles']}), max in a row {link['max_consecutive_late']}; "
            f"driver (its session): late {link['driver_session_late_answers']}, "
            f"p99 {ms(link['driver_answer_p99_ms'])} ms"
        )
    return 0
