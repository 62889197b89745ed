"""A cell loads an operator's memory from the database when the operator takes control or
a tool is mounted: another cell may have taught it since."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from support.polling import wait_until

from app.learning import MRAN
from app.learning.presets import preset_parameters
from app.runtime.control_port import CoreState, SelectTool, SetOperator
from app.service import Service
from app.settings import Settings
from app.store.database import sqlite_url

TOOL = "laser_vibrometer"


def _network(weight: float, **params) -> MRAN:
    return MRAN.from_units(np.array([[1.95, 0.0, 1.0]]), np.full((1, 3), 0.2), np.array([weight]), **params)


@pytest.fixture
def cell(tmp_path: Path) -> Iterator[Service]:
    """A started service (the core in its own process) on a database that another cell
    shares."""
    settings = Settings(
        data_dir=tmp_path / "cell",
        database_url=sqlite_url(tmp_path / "site.sqlite3"),
        admin_password="reload-tests",
    )
    service = Service.build(settings)
    service.start()
    yield service
    service.stop()


def _taught_elsewhere(service: Service, tool: str, weight: float) -> int:
    """Another cell's commit of admin's memory for ``tool``; returns its revision."""
    net = _network(weight, **preset_parameters(service.settings.mran_preset))
    state = net.to_state()
    return service.repository.replace_memory(
        "admin", tool, state=state, units=net.n_units, parameters=state["params"], preset="product"
    ).revision


def _state(service: Service) -> CoreState:
    return service.control.state()


def _uses(service: Service, weight: float) -> bool:
    """Whether the loop's learned offset is the taught network's at the loop's place."""
    report = _state(service).snapshot.report
    expected = _network(weight).predict_one(report.position)
    return abs(report.learned_offset - expected) < 1e-9 and expected != 0.0


def test_taking_control_loads_the_latest_revision(cell: Service) -> None:
    revision = _taught_elsewhere(cell, TOOL, -0.15)
    first_tick = _state(cell).snapshot.tick
    assert _state(cell).memory.units == 0, "the cell has not seen it yet"
    cell.control.send(SetOperator("admin"))  # what the websocket does when admin takes control
    wait_until(lambda: _state(cell).memory.committed_revision == revision)
    wait_until(lambda: _state(cell).memory.units == 1)
    wait_until(lambda: _uses(cell, -0.15))  # the loop uses it
    assert cell.control.running and _state(cell).snapshot.tick > first_tick


def test_mounting_a_tool_loads_its_latest_revision(cell: Service) -> None:
    revision = _taught_elsewhere(cell, "gripper", 0.1)
    cell.control.ask(SelectTool("gripper"))
    wait_until(lambda: _state(cell).memory.committed_revision == revision)
    wait_until(lambda: _state(cell).memory.units == 1)
    wait_until(lambda: _uses(cell, 0.1))


def test_a_forget_elsewhere_is_loaded_too(cell: Service) -> None:
    _taught_elsewhere(cell, TOOL, -0.15)
    cell.control.send(SetOperator("admin"))
    wait_until(lambda: _state(cell).memory.units == 1)
    forgotten = cell.repository.forget_memory("admin", TOOL).revision
    cell.control.send(SetOperator("admin"))
    wait_until(lambda: _state(cell).memory.committed_revision == forgotten)
    wait_until(lambda: _state(cell).memory.units == 0)
    assert _state(cell).snapshot.report.learned_offset == 0.0
