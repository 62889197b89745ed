"""Shared fixtures: the real cell model from the URDFs in robots/, a real PostgreSQL server."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest
from support.postgres import PostgresUnavailableError, fresh_database, postgres_server

from app.control import CellController
from app.drivers.simulated_servo import simulated_drivers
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


@pytest.fixture(scope="session")
def postgres_server_url() -> Iterator[str]:
    """A PostgreSQL server for this test session (``LCP_TEST_POSTGRES_URL``, or a throwaway
    one started here); skips where none can be had, but fails in CI."""
    try:
        with postgres_server() as url:
            yield url
    except PostgresUnavailableError as reason:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI needs PostgreSQL for these tests: {reason}")
        pytest.skip(f"no PostgreSQL server: {reason}")


@pytest.fixture
def postgres_url(postgres_server_url: str) -> Iterator[str]:
    """The URL of a fresh, empty PostgreSQL database of this test alone."""
    with fresh_database(postgres_server_url) as url:
        yield url
