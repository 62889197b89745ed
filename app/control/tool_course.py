"""Joystick axes that take the GR tool to a goal point: an emulated operator's hand.

Used by the experiments, the benchmarks and the tests to drive the GR along a course
through the same jog interface an operator's joystick uses.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from app.control.cell_controller import CellController


def axes_toward(
    tool_position: np.ndarray,
    goal: np.ndarray,
    *,
    speed: float,
    max_speed: float,
    slow_radius: float = 0.05,
) -> np.ndarray:
    """Axes (x, y, z, yaw) moving the tool toward ``goal`` at ``speed`` [m/s].

    The speed ramps down linearly inside ``slow_radius`` [m] so the tool settles on the
    goal; ``max_speed`` [m/s] is the jog's speed at full deflection.
    """
    error = np.asarray(goal, dtype=float) - np.asarray(tool_position, dtype=float)
    distance = float(np.linalg.norm(error))
    axes = np.zeros(4)
    if distance < 1e-9:
        return axes
    wanted = speed * min(1.0, distance / slow_radius)
    axes[:3] = np.clip(error / distance * wanted / max_speed, -1.0, 1.0)
    return axes


def drive_tool_to(
    controller: CellController,
    goal: np.ndarray,
    *,
    zoom: float = 1.0,
    speed: float = 0.25,
    move_fr: bool = False,
    max_steps: int = 3000,
) -> float:
    """Jog the GR tool to ``goal`` [m] in simulated time; returns the distance left [m]."""
    cell = controller.cell
    max_speed = controller.jog.parameters.max_speed
    for _ in range(max_steps):
        tool = controller.configuration.frame_position(cell.tool_frame)
        if np.linalg.norm(goal - tool) < 5e-4:
            break
        axes = axes_toward(tool, goal, speed=speed, max_speed=max_speed)
        controller.step(axes, zoom, move_fr=move_fr)
    tool = controller.read_state().frame_position(cell.tool_frame)
    return float(np.linalg.norm(goal - tool))
