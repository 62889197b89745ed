"""Shared fixtures: the real cell model from the URDFs in robots/."""

from __future__ import annotations

import pytest

from app.control import CellController, simulated_drivers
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
