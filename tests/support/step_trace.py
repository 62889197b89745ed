"""What the control step commands along the benchmark courses, step by step: the record
that a faster step must reproduce (tests/control/test_step_equivalence.py).

The course is ``bench control``'s: the GR drives A → B → C → B → A → C → A at 0.25 m/s,
turning the tool a quarter yaw at each point (``turns``), the camera following at 1 m
with the line of sight and occlusion avoidance on; halfway, the camera also takes a
viewpoint offset, so that the viewpoint task is live too.
"""

from __future__ import annotations

import numpy as np

from app.control import CellController
from app.control.tool_course import axes_toward
from app.drivers.simulated_servo import simulated_drivers
from app.kinematics import CellModel, load_cell_description

RATE_HZ = 100.0
FIELDS = (
    "fr_velocity",
    "gr_velocity",
    "fr_q",
    "gr_q",
    "active_constraints",
    "fr_clearance",
    "gr_clearance",
    "fr_monitor_scale",
    "gr_monitor_scale",
    "los_clearance_m",
    "visible",
    "zoom_distance",
    "camera_direction",  # (the pointing error itself is an arccos: ill-conditioned near 0)
    "camera_position",
)


def trace(steps: int, turns: bool) -> dict[str, np.ndarray]:
    """Each of :data:`FIELDS` of every step's report, stacked (one row per step)."""
    cell = CellModel(load_cell_description())
    dt = 1.0 / RATE_HZ
    fr, gr = simulated_drivers(cell, dt)
    controller = CellController(cell, fr, gr, dt)
    course = [np.array(cell.description.locations[n].position) for n in "ABCBACA"]
    turn_ticks = round(np.pi / 2 / controller.jog.parameters.max_yaw_rate / dt)
    leg, turn = 0, 0
    for _ in range(300):  # settle on the first point
        controller.step(np.zeros(4), 1.0)
    rows: dict[str, list] = {name: [] for name in FIELDS}
    for index in range(steps):
        if turn > 0:
            turn -= 1
            axes = np.array([0.0, 0.0, 0.0, 1.0 if leg % 2 else -1.0])
        else:
            tool = controller.configuration.frame_position(cell.tool_frame)
            if np.linalg.norm(course[leg] - tool) < 2e-3:
                leg = (leg + 1) % len(course)
                turn = turn_ticks if turns else 0
            axes = axes_toward(tool, course[leg], speed=0.25, max_speed=0.25)
        viewpoint = (0.2, -0.1) if index >= steps // 2 else None
        report = controller.step(axes, 1.0, viewpoint=viewpoint)
        for name in FIELDS:
            rows[name].append(getattr(report, name))
    return {name: np.array(values, dtype=float) for name, values in rows.items()}
