"""A cell loads an operator's memory from the database when the operator takes control or
a tool is mounted: another cell may have taught it since."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from polling import wait_until

from app.learning import MRAN
from app.service import Service
from app.settings import Settings
from app.store.database import sqlite_url

TOOL = "laser_vibrometer"


def _network(weight: float, **params) -> MRAN:
    return MRAN.from_units(np.array([[1.95, 0.0, 1.0]]), np.full((1, 3), 0.2), np.array([weight]),
                           **params)


@pytest.fixture
def cell(tmp_path: Path) -> Iterator[Service]:
    """A started service (the loop in a thread of this process) on a database that another
    cell shares."""
    settings = Settings(data_dir=tmp_path / "cell", database_url=sqlite_url(tmp_path / "site.sqlite3"),
                        admin_password="reload-tests", control_process=False)
    service = Service.build(settings)
    service.start()
    yield service
    service.stop()


def _taught_elsewhere(service: Service, tool: str, weight: float) -> int:
    """Another cell's commit of admin's memory for ``tool``; returns its revision."""
    net = _network(weight, **service.memory.params)
    state = net.to_state()
    return service.repository.replace_memory("admin", tool, state=state, units=net.n_units,
                                             parameters=state["params"], preset="product").revision


def test_taking_control_loads_the_latest_revision(cell: Service) -> None:
    revision = _taught_elsewhere(cell, TOOL, -0.15)
    first_tick = cell.loop.snapshot.tick
    assert cell.memory.n_units("admin", TOOL) == 0, "the cell has not seen it yet"
    cell.loop.set_operator("admin")  # what the websocket does when admin takes control
    wait_until(lambda: cell.writer.committed_revision("admin", TOOL) == revision)
    wait_until(lambda: cell.memory.n_units("admin", TOOL) == 1)
    assert cell.memory.calc("admin", TOOL, [1.95, 0.0, 1.0]) == pytest.approx(-0.15)
    wait_until(lambda: cell.loop.snapshot.report.learned_offset != 0.0)  # the loop uses it
    assert cell.loop.running and cell.loop.snapshot.tick > first_tick


def test_mounting_a_tool_loads_its_latest_revision(cell: Service) -> None:
    revision = _taught_elsewhere(cell, "gripper", 0.1)
    assert cell.memory.n_units("admin", "gripper") == 0
    cell.loop.select_tool("gripper")
    wait_until(lambda: cell.writer.committed_revision("admin", "gripper") == revision)
    wait_until(lambda: cell.memory.n_units("admin", "gripper") == 1)
    assert cell.memory.calc("admin", "gripper", [1.95, 0.0, 1.0]) == pytest.approx(0.1)


def test_a_forget_elsewhere_is_loaded_too(cell: Service) -> None:
    _taught_elsewhere(cell, TOOL, -0.15)
    cell.loop.set_operator("admin")
    wait_until(lambda: cell.memory.n_units("admin", TOOL) == 1)
    forgotten = cell.repository.forget_memory("admin", TOOL).revision
    cell.loop.set_operator("admin")
    wait_until(lambda: cell.writer.committed_revision("admin", TOOL) == forgotten)
    wait_until(lambda: cell.memory.n_units("admin", TOOL) == 0)
    assert cell.memory.calc("admin", TOOL, [1.95, 0.0, 1.0]) == 0.0
