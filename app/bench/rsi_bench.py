"""``learning-camera bench rsi``: the RSI drivers answering simulated KR C4s under a control load.

This process holds what the control process will: the FR and GR drivers, each answering
from its own thread (``--answer thread``) or from a process of its own (``--answer
process``, :mod:`app.drivers.rsi_process`), and a control thread at ``--control-rate`` that commands both a
synthetic trajectory (every joint on a slow sine within its limits) after doing the work of
a real control step (``--work step``: one step of a second, simulated cell, pinocchio and
numpy holding the GIL as the live loop does; ``idle``: none). The simulated controllers run
in a child process, as the real ones run on their own machines, and say what the robot
sees: late answers (not back before the next cycle) and the round trip.

Measured per link: packets, the driver's answer time from the kernel's receive timestamp to
the send (p50, p99, max), its late answers (above half the cycle) and the longest run of
them, and the robot side's late answers and round trip.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import multiprocessing
import os
import sys
import threading
import time

import numpy as np

from app.bench.timing import percentiles_ms


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of this benchmark."""
    parser.add_argument("--seconds", type=float, default=20.0, help="measured time")
    parser.add_argument("--cycle-ms", type=int, choices=(4, 12), default=4, help="RSI cycle")
    parser.add_argument("--robots", nargs="+", choices=("fr", "gr"), default=["fr", "gr"])
    parser.add_argument("--control-rate", type=float, default=100.0, help="control rate [Hz]")
    parser.add_argument("--work", choices=("step", "idle"), default="step",
                        help="what the control thread computes each tick besides commanding")
    parser.add_argument("--switch-interval-ms", type=float, default=None,
                        help="sys.setswitchinterval for this process (Python's default: 5 ms)")
    parser.add_argument("--answer", choices=("thread", "process"), default="thread",
                        help="where the drivers answer: a thread of this process, or a process each")
    parser.add_argument("--realtime-priority", type=int, default=0,
                        help="SCHED_FIFO priority of the answering threads and of the simulated "
                             "controllers (needs CAP_SYS_NICE)")


def _controllers(addresses: dict[str, tuple[str, int]], cycle_s: float, priority: int,
                 connection) -> None:
    """Child process: one simulated controller per driver until told to stop; report back.

    ``priority`` > 0 runs them with SCHED_FIFO (their threads inherit it), as real
    controllers run on real-time machines of their own.
    """
    from app.drivers.rsi_robot import simulator_for_cell

    if priority > 0:
        with contextlib.suppress(OSError, AttributeError):
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))

    simulators = {robot: simulator_for_cell(robot, address, cycle_s=cycle_s, timeout=10**9)
                  for robot, address in addresses.items()}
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
        }
    connection.send(report)


def _trajectory(lower: np.ndarray, upper: np.ndarray, q0: np.ndarray, t: float) -> np.ndarray:
    """Each joint on its own slow sine around ``q0``, well inside its limits."""
    reach = 0.2 * np.minimum(q0 - lower, upper - q0)
    phases = np.arange(q0.size)
    return q0 + reach * np.sin(2.0 * math.pi * 0.25 * t + phases)


def run(args: argparse.Namespace) -> int:
    """Run the drivers against simulated controllers for ``args.seconds``; print the figures."""
    from app.control import CellController, simulated_drivers
    from app.drivers.rsi import build_rsi_driver
    from app.kinematics import CellModel, load_cell_description

    if args.switch_interval_ms is not None:
        sys.setswitchinterval(args.switch_interval_ms / 1000.0)
    cycle_s = args.cycle_ms / 1000.0
    cell = CellModel(load_cell_description())
    window = int(args.seconds / cycle_s * 1.5) + 1000
    if args.answer == "process":
        from app.drivers.rsi_process import build_rsi_driver_process

        drivers = {robot: build_rsi_driver_process(cell, robot, "127.0.0.1", 0, cycle_s=cycle_s,
                                                   latency_window=window,
                                                   realtime_priority=args.realtime_priority)
                   for robot in args.robots}
    else:
        drivers = {robot: build_rsi_driver(cell, robot, "127.0.0.1", 0, cycle_s=cycle_s,
                                           latency_window=window,
                                           realtime_priority=args.realtime_priority).start()
                   for robot in args.robots}
    parent, child = multiprocessing.get_context("spawn").Pipe()
    controllers = multiprocessing.get_context("spawn").Process(
        target=_controllers,
        args=({r: d.address for r, d in drivers.items()}, cycle_s, args.realtime_priority, child))
    controllers.start()
    for driver in drivers.values():
        driver.wait_connected(30.0)  # the child imports pinocchio first

    work_cell = CellModel(load_cell_description())
    period = 1.0 / args.control_rate
    controller = CellController(work_cell, *simulated_drivers(work_cell, period), period)
    indices = {"fr": cell.fr, "gr": cell.gr}
    origins = {robot: d.read_positions() for robot, d in drivers.items()}
    stop = threading.Event()
    step_ns: list[int] = []

    def control() -> None:
        start = time.perf_counter()
        tick = 0
        while not stop.is_set():
            begin = time.perf_counter_ns()
            if args.work == "step":
                controller.step(np.array([0.02, 0.0, 0.0, 0.0]), 1.0)
            t = time.perf_counter() - start
            for robot, driver in drivers.items():
                index = indices[robot]
                driver.command_positions(_trajectory(index.lower, index.upper, origins[robot], t))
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
        links.append({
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
        })
    step = percentiles_ms(step_ns)
    figures = {
        "cycle_ms": args.cycle_ms,
        "seconds": args.seconds,
        "control_rate_hz": args.control_rate,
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
    print(f"RSI at {args.cycle_ms} ms for {args.seconds:g} s, answering in a {args.answer}, "
          f"control at {args.control_rate:g} Hz "
          f"({args.work}: tick p50 {step['p50']:.2f} ms, p99 {step['p99']:.2f} ms), "
          f"switch interval {figures['switch_interval_ms']:g} ms, load {figures['load_average']}")
    for link in links:
        print(f"  {link['robot']}: {link['packets']} packets, answer p50 {link['answer_p50_ms']:.3f} ms "
              f"p99 {link['answer_p99_ms']:.3f} ms max {link['answer_max_ms']:.3f} ms, "
              f"late {link['late_answers']} ({100 * link['late_ratio']:.3f} %), "
              f"max in a row {link['max_consecutive_late']}; robot side: late "
              f"{link['robot_late_answers']} (max in a row {link['robot_max_consecutive_late']}), "
              f"round trip p99 {link['round_trip_p99_ms']:.3f} ms")
    return 0
