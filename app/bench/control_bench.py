"""``learning-camera bench control``: wall time of one control step of both robots.

A step is what the control loop runs every tick: read both robots, kinematics and
Jacobians, near-pair distances, the GR jog solve, the FR camera solve with its limits and
monitor, and the servo commands. The GR drives the paper's course (A → B → C → …) at
0.25 m/s so that distances, collision levels and tracking are all live. As a baseline in
the same run, the bare pinocchio kinematics (``CellConfiguration.update``) is timed too.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from app.bench.timing import percentiles_ms
from app.control import CellController, simulated_drivers
from app.control.tool_course import axes_toward
from app.kinematics import CellModel, load_cell_description
from app.loop.control_loop import spin_until


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of this benchmark."""
    parser.add_argument("--steps", type=int, default=10_000, help="control steps to time")
    parser.add_argument("--rate", type=float, default=100.0, help="control rate [Hz]")
    parser.add_argument("--gap-ms", type=float, default=0.0,
                        help="wait this long before each step, as the live loop does")
    parser.add_argument("--wait", choices=("sleep", "spin"), default="sleep",
                        help="how to wait the gap: sleep, or spin (as LCP_CONTROL_WAIT=spin)")


def time_steps(steps: int, rate_hz: float, gap_ms: float = 0.0,
               wait: str = "sleep") -> tuple[list[int], list[int]]:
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
        if gap_ms > 0 and wait == "spin":
            spin_until(time.perf_counter() + gap_ms / 1000.0, time.perf_counter)
        elif gap_ms > 0:
            time.sleep(gap_ms / 1000.0)
        start = clock()
        controller.step(axes, 1.0)
        step_ns.append(clock() - start)
        q = controller.configuration.q.copy()
        start = clock()
        controller.configuration.update(q)
        kinematics_ns.append(clock() - start)
    return step_ns, kinematics_ns


def run(args: argparse.Namespace) -> int:
    """Time ``args.steps`` control steps; print a table or JSON."""
    step_ns, kinematics_ns = time_steps(args.steps, args.rate, args.gap_ms, args.wait)
    step = percentiles_ms(step_ns)
    base = percentiles_ms(kinematics_ns)
    if args.json:
        print(json.dumps({
            "steps": args.steps,
            "step_p50_ms": step["p50"],
            "step_p99_ms": step["p99"],
            "kinematics_p50_ms": base["p50"],
            "kinematics_p99_ms": base["p99"],
            "gap_ms": args.gap_ms,
            "wait": args.wait,
        }))
        return 0
    from rich.console import Console
    from rich.table import Table

    gap = f", {args.gap_ms:g} ms {args.wait} before each" if args.gap_ms > 0 else ", back to back"
    table = Table(title=f"One control step of both robots ({args.steps} steps{gap})")
    for column in ("what", "p50 (ms)", "p99 (ms)", "max (ms)", "p50 / kinematics"):
        table.add_column(column, justify="right" if column != "what" else "left")
    for name, figures in (("full control step", step), ("kinematics only (baseline)", base)):
        table.add_row(name, f"{figures['p50']:.4f}", f"{figures['p99']:.4f}",
                      f"{figures['max']:.3f}", f"{figures['p50'] / base['p50']:.1f}×")
    Console().print(table)
    return 0
