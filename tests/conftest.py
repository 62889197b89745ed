"""Shared fixtures: the real cell model from the URDFs in robots/."""

from __future__ import annotations

import numpy as np
import pytest

from app.control import CellController, simulated_drivers
from app.control.tool_course import axes_toward
from app.kinematics import CellModel, load_cell_description

CONTROL_PERIOD = 0.01  # [s], the service's default 100 Hz


@pytest.fixture(scope="session")
def cell() -> CellModel:
    """The cell model (tool: the laser vibrometer); tests that change the tool restore it."""
    return CellModel(load_cell_description())


@pytest.fixture
def controller(cell: CellModel) -> CellController:
    """A controller over freshly simulated FR and GR servos at their start poses."""
    cell.select_tool("laser_vibrometer")
    fr, gr = simulated_drivers(cell, CONTROL_PERIOD)
    return CellController(cell, fr, gr, CONTROL_PERIOD)


def drive_tool_to(controller: CellController, goal: np.ndarray, *, zoom: float = 1.0,
                  speed: float = 0.25, move_fr: bool = False, max_steps: int = 3000) -> float:
    """Jog the GR tool to ``goal`` [m]; returns the remaining distance [m]."""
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
