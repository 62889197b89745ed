"""Joystick axes that take the GR tool to a goal point: an emulated operator's hand.

Used by the experiments, the benchmarks and the tests to drive the GR along a course
through the same jog interface an operator's joystick uses.
"""

from __future__ import annotations

import numpy as np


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
