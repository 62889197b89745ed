"""Viewpoint corrections reach the database as the zoom's do: logged, committed, reloaded."""

from __future__ import annotations

import time

import numpy as np
import pytest
from support.polling import wait_until

from app.control import CellController
from app.drivers.simulated_servo import simulated_drivers
from app.learning.journaled_memory import JournaledMemory
from app.learning.preference_networks import PreferenceNetworks
from app.learning.presets import preset_parameters
from app.loop.correction_recorder import CorrectionRecorder
from app.loop.joystick import JoystickInput
from app.loop.learning_camera import LearningCamera
from app.store.database import make_engine, upgrade
from app.store.memory_sync import MemorySync
from app.store.repository import Repository

TOOL = "laser_vibrometer"


@pytest.fixture
def store(tmp_path):
    url = f"sqlite:///{tmp_path / 'cell.db'}"
    upgrade(url)
    engine = make_engine(url)
    repository = Repository(engine)
    repository.create_operator("ada", "hash", "operator")
    repository.sync_tools([(TOOL, "Laser vibrometer")])
    yield repository
    engine.dispose()


def test_viewpoint_corrections_are_committed_and_a_fresh_cell_retrieves_them(cell, store):
    memory = JournaledMemory(3, preset_parameters("product"))
    writer = MemorySync(store, memory, "product")
    writer.start()
    recorder = CorrectionRecorder(writer.requests)
    fr, gr = simulated_drivers(cell, 0.01)
    camera = LearningCamera(CellController(cell, fr, gr, 0.01), memory)
    try:
        for axes in ({"view_azimuth": 1.0}, {"zoom": -1.0, "view_elevation": -1.0}, {}):
            for _ in range(60):
                report = camera.tick(JoystickInput(deadman=True, **axes), "ada", TOOL)
                trained = report.trained or any(report.view_trained)
                revision = memory.revision("ada", TOOL) if trained else 0
                recorder.record(
                    report, "ada", TOOL, axes.get("zoom", 0.0), revision, time.monotonic(), halted=False
                )
        recorder.flush()
        live_revision = memory.revision("ada", TOOL)
        assert live_revision == 12, "6 policy ticks of each correction, one revision each"
        wait_until(lambda: memory.journal_after("ada", TOOL, 0) == [], timeout=10)
    finally:
        writer.stop()
    record = store.memory("ada", TOOL)
    assert record.revision == 12 and record.state["version"] == 2
    p = report.position
    stored = PreferenceNetworks.from_state(record.state)
    assert stored.predict_viewpoint(p) == memory.calc_viewpoint("ada", TOOL, p), "bit for bit"
    assert stored.predict_one(p) == memory.calc("ada", TOOL, p)
    azimuth, elevation = stored.predict_viewpoint(p)
    assert azimuth > 0.03 and elevation < -0.03
    total, page = store.corrections(operator="ada", offset=0, limit=20)
    assert total == 12
    first = page[-1]  # oldest: azimuth only
    assert first["error"] == 0.0 and first["azimuth_error"] == pytest.approx(0.02)
    assert first["elevation_error"] is None
    last = page[0]
    assert last["error"] == pytest.approx(-0.02) and last["elevation_error"] == pytest.approx(-0.02)
    assert last["azimuth_error"] is None
    fresh = JournaledMemory(3, preset_parameters("product"))
    fresh.load("ada", TOOL, record.state, revision=record.revision)
    assert np.allclose(fresh.calc_viewpoint("ada", TOOL, p), (azimuth, elevation), rtol=0, atol=0)
