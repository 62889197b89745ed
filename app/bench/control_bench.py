"""``learning-camera bench control``: wall time of one control step of both robots.

A step is what the control loop runs every tick: read both robots, kinematics and
Jacobians, near-pair distances, the GR jog solve, the FR camera solve with its limits and
monitor, and the servo commands, with the line of sight to the tool and occlusion
avoidance. The GR drives the paper's course (A → B → C → …) at 0.25 m/s so that
distances, collision levels and tracking are all live; at each point it turns the tool
a quarter of a yaw, so that the line of sight passes near the GR's bodies. Baselines in
the same run, stepped alternately with it on the same course: the same step without the
line of sight and the avoidance (``measure_visibility=False``), and the bare pinocchio
kinematics (``CellConfiguration.update``).

With ``--memory-units K`` it also times Algorithm 1's whole tick as the loop runs it
(``LearningCamera.tick``: the memory's lookup at the tool, the step, and at every policy
tick a correction at full deflection that trains the memory), once with a memory of
:data:`SMALL_MEMORY` units and once with K (the largest allowed: ``LCP_MAX_MEMORY_UNITS``,
2000), in the same run, against the tick's budget (the period). The memory is full at K,
so its corrections are EKF steps on the existing units, as in the service.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from app.bench.timing import percentiles_ms
from app.control import CellController
from app.control.tool_course import axes_toward
from app.drivers.simulated_servo import simulated_drivers
from app.kinematics import CellModel, load_cell_description
from app.learning import MRAN, PreferenceMemory
from app.learning.presets import preset_parameters
from app.loop.control_loop import spin_until
from app.loop.joystick import JoystickInput
from app.loop.learning_camera import LearningCamera, ZoomParameters

SMALL_MEMORY = 10  # [units] the baseline memory of --memory-units
WORK_VOLUME = ((1.8, -0.55, 0.6), (2.05, 0.55, 1.45))  # [m] where the GR tool works


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of this benchmark."""
    parser.add_argument("--steps", type=int, default=10_000, help="control steps to time")
    parser.add_argument("--rate", type=float, default=100.0, help="control rate [Hz]")
    parser.add_argument(
        "--gap-ms", type=float, default=0.0, help="wait this long before each step, as the live loop does"
    )
    parser.add_argument(
        "--wait",
        choices=("sleep", "spin"),
        default="sleep",
        help="how to wait the gap: sleep, or spin (as LCP_CONTROL_WAIT=spin)",
    )
    parser.add_argument(
        "--memory-units",
        type=int,
        default=0,
        metavar="K",
        help="also time Algorithm 1's whole tick with a memory of K units "
        f"(e.g. 2000, LCP_MAX_MEMORY_UNITS) against one of {SMALL_MEMORY}",
    )
    parser.add_argument(
        "--no-turns",
        dest="turns",
        action="store_false",
        help="no quarter yaw at the points (the course before occlusion avoidance)",
    )


def wait_gap(gap_ms: float, wait: str) -> None:
    """Wait ``gap_ms`` [ms] before a step as the live loop waits between ticks: ``"sleep"``
    or ``"spin"`` (as LCP_CONTROL_WAIT); nothing for 0 (steps back to back)."""
    if gap_ms > 0 and wait == "spin":
        spin_until(time.perf_counter() + gap_ms / 1000.0, time.perf_counter)
    elif gap_ms > 0:
        time.sleep(gap_ms / 1000.0)


def time_steps(
    steps: int, rate_hz: float, gap_ms: float = 0.0, wait: str = "sleep"
) -> tuple[list[int], list[int]]:
    """Wall times [ns] of ``steps`` control steps and of the bare kinematics after each.

    ``gap_ms`` > 0 waits that long before each step (``wait``: "sleep" or "spin"), as the
    live loop does between ticks; 0 runs the steps back to back.
    """
    cell = CellModel(load_cell_description())
    dt = 1.0 / rate_hz
    fr, gr = simulated_drivers(cell, dt)
    controller = CellController(cell, fr, gr, dt)
    course = [np.array(cell.description.locations[n].position) for n in "ABCBACA"]
    leg = 0
    for _ in range(300):  # settle on the first point; not timed
        controller.step(np.zeros(4), 1.0)
    step_ns, kinematics_ns = [], []
    clock = time.perf_counter_ns
    for _ in range(steps):
        tool = controller.configuration.frame_position(cell.tool_frame)
        if np.linalg.norm(course[leg] - tool) < 2e-3:
            leg = (leg + 1) % len(course)
        axes = axes_toward(tool, course[leg], speed=0.25, max_speed=0.25)
        wait_gap(gap_ms, wait)
        start = clock()
        controller.step(axes, 1.0)
        step_ns.append(clock() - start)
        q = controller.configuration.q.copy()
        start = clock()
        controller.configuration.update(q)
        kinematics_ns.append(clock() - start)
    return step_ns, kinematics_ns


def full_memory(units: int, seed: int = 0) -> PreferenceMemory:
    """A memory (product preset) whose one network has ``units`` units over the work
    volume and is full (``max_units = units``)."""
    rng = np.random.default_rng(seed)
    memory = PreferenceMemory(3, preset_parameters("product"), max_units=units)
    params = {k: v for k, v in memory.params.items() if k != "max_units"}
    net = MRAN.from_units(
        rng.uniform(*WORK_VOLUME, (units, 3)),
        np.full((units, 3), 0.1),
        rng.uniform(-0.3, 0.3, units),
        max_units=units,
        **params,
    )
    memory.load("bench", "laser_vibrometer", net.to_state())
    return memory


def time_learning_ticks(steps: int, rate_hz: float, units: int) -> dict[str, list[int]]:
    """Wall times [ns] of ``steps`` ticks of Algorithm 1 with a full memory of ``units``
    units: ``"tick"`` every tick, ``"policy"`` the policy ticks (those that train)."""
    cell = CellModel(load_cell_description())
    cell.select_tool("laser_vibrometer")
    dt = 1.0 / rate_hz
    fr, gr = simulated_drivers(cell, dt)
    controller = CellController(cell, fr, gr, dt)
    camera = LearningCamera(controller, full_memory(units), ZoomParameters(train_every=10))
    course = [np.array(cell.description.locations[n].position) for n in "ABCBACA"]
    leg, ticks, policy = 0, [], []
    clock = time.perf_counter_ns
    for index in range(300 + steps):  # 300 to settle, not timed
        tool = controller.configuration.frame_position(cell.tool_frame)
        if np.linalg.norm(course[leg] - tool) < 2e-3:
            leg = (leg + 1) % len(course)
        x, y, z, yaw = axes_toward(tool, course[leg], speed=0.25, max_speed=0.25)
        joystick = JoystickInput(x, y, z, yaw, zoom=-1.0 if index % 20 < 10 else 1.0, deadman=True)
        start = clock()
        report = camera.tick(joystick, "bench", "laser_vibrometer")
        elapsed = clock() - start
        if index >= 300:
            ticks.append(elapsed)
            if report.policy_tick:
                policy.append(elapsed)
    assert camera.memory.n_units("bench", "laser_vibrometer") == units, "the full memory grew"
    return {"tick": ticks, "policy": policy}


def _memory_rows(args: argparse.Namespace) -> list[dict]:
    rows = []
    for units in (SMALL_MEMORY, args.memory_units):
        times = time_learning_ticks(args.steps, args.rate, units)
        tick, policy = percentiles_ms(times["tick"]), percentiles_ms(times["policy"])
        rows.append(
            {
                "memory_units": units,
                "tick_p50_ms": tick["p50"],
                "tick_p99_ms": tick["p99"],
                "tick_max_ms": tick["max"],
                "policy_tick_p50_ms": policy["p50"],
                "policy_tick_p99_ms": policy["p99"],
                "budget_ms": 1000.0 / args.rate,
            }
        )
    return rows


def time_compared_steps(
    steps: int, rate_hz: float, gap_ms: float = 0.0, wait: str = "sleep", turns: bool = True
) -> dict[str, list[int]]:
    """Wall times [ns] of ``steps`` control steps ("step"), of as many steps without the
    line of sight ("without_sight", a second controller stepped alternately on the same
    course), and of the bare kinematics after each ("kinematics").

    ``gap_ms`` > 0 waits that long before each step (``wait``: "sleep" or "spin"), as the
    live loop does between ticks; 0 runs the steps back to back. ``turns`` False drives
    the course without the quarter yaws.
    """
    cell = CellModel(load_cell_description())
    dt = 1.0 / rate_hz
    controllers = {}
    for name, measure in (("step", True), ("without_sight", False)):
        fr, gr = simulated_drivers(cell, dt)
        controllers[name] = CellController(cell, fr, gr, dt, measure_visibility=measure)
    course = [np.array(cell.description.locations[n].position) for n in "ABCBACA"]
    turn_ticks = round(np.pi / 2 / controllers["step"].jog.parameters.max_yaw_rate / dt)
    state = {name: {"leg": 0, "turn": 0} for name in controllers}
    for controller in controllers.values():
        for _ in range(300):  # settle on the first point; not timed
            controller.step(np.zeros(4), 1.0)
    times: dict[str, list[int]] = {"step": [], "without_sight": [], "kinematics": []}
    clock = time.perf_counter_ns

    def axes_for(name: str, controller: CellController) -> np.ndarray:
        where = state[name]
        if where["turn"] > 0:  # a quarter yaw at the point reached, alternately left, right
            where["turn"] -= 1
            return np.array([0.0, 0.0, 0.0, 1.0 if where["leg"] % 2 else -1.0])
        tool = controller.configuration.frame_position(cell.tool_frame)
        if np.linalg.norm(course[where["leg"]] - tool) < 2e-3:
            where["leg"] = (where["leg"] + 1) % len(course)
            where["turn"] = turn_ticks if turns else 0
        return axes_toward(tool, course[where["leg"]], speed=0.25, max_speed=0.25)

    for _ in range(steps):
        for name, controller in controllers.items():
            axes = axes_for(name, controller)
            wait_gap(gap_ms, wait)
            start = clock()
            controller.step(axes, 1.0)
            times[name].append(clock() - start)
        controller = controllers["step"]
        q = controller.configuration.q.copy()
        start = clock()
        controller.configuration.update(q)
        times["kinematics"].append(clock() - start)
    return times


def run(args: argparse.Namespace) -> int:
    """Time ``args.steps`` control steps; print a table or JSON."""
    times = time_compared_steps(args.steps, args.rate, args.gap_ms, args.wait, args.turns)
    step = percentiles_ms(times["step"])
    plain = percentiles_ms(times["without_sight"])
    base = percentiles_ms(times["kinematics"])
    memory_rows = _memory_rows(args) if args.memory_units > 0 else []
    if args.json:
        figures = {
            "steps": args.steps,
            "step_p50_ms": step["p50"],
            "step_p99_ms": step["p99"],
            "without_sight_p50_ms": plain["p50"],
            "without_sight_p99_ms": plain["p99"],
            "sight_p50_ratio": step["p50"] / plain["p50"],
            "sight_p99_ratio": step["p99"] / plain["p99"],
            "kinematics_p50_ms": base["p50"],
            "kinematics_p99_ms": base["p99"],
            "gap_ms": args.gap_ms,
            "wait": args.wait,
            "turns": args.turns,
        }
        if memory_rows:
            figures["algorithm_1_ticks"] = memory_rows
        print(json.dumps(figures))
        return 0
    from rich.console import Console
    from rich.table import Table

    gap = f", {args.gap_ms:g} ms {args.wait} before each" if args.gap_ms > 0 else ", back to back"
    gap += ", quarter yaws at the points" if args.turns else ", no turns"
    table = Table(title=f"One control step of both robots ({args.steps} steps{gap})")
    for column in (
        "what",
        "p50 (ms)",
        "p99 (ms)",
        "max (ms)",
        "p50 / kinematics",
        "p50, p99 / without sight",
    ):
        table.add_column(column, justify="right" if column != "what" else "left")
    for name, figures in (
        ("full control step", step),
        ("without line of sight and avoidance", plain),
        ("kinematics only (baseline)", base),
    ):
        table.add_row(
            name,
            f"{figures['p50']:.4f}",
            f"{figures['p99']:.4f}",
            f"{figures['max']:.3f}",
            f"{figures['p50'] / base['p50']:.1f}×",
            f"{figures['p50'] / plain['p50']:.2f}×, {figures['p99'] / plain['p99']:.2f}×",
        )
    Console().print(table)
    if memory_rows:
        table = Table(
            title=f"Algorithm 1's whole tick by memory size ({args.steps} ticks, "
            f"budget {1000.0 / args.rate:g} ms)"
        )
        for column in (
            "memory units",
            "tick p50",
            "tick p99",
            "tick max",
            "training tick p50",
            "training tick p99",
        ):
            table.add_column(column + (" (ms)" if column != "memory units" else ""), justify="right")
        for row in memory_rows:
            table.add_row(
                str(row["memory_units"]),
                f"{row['tick_p50_ms']:.3f}",
                f"{row['tick_p99_ms']:.3f}",
                f"{row['tick_max_ms']:.3f}",
                f"{row['policy_tick_p50_ms']:.3f}",
                f"{row['policy_tick_p99_ms']:.3f}",
            )
        Console().print(table)
    return 0
