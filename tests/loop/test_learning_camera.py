"""Algorithm 1 over the cell: lookup, correction, training, zoom limits, policy ticks."""

from __future__ import annotations

import numpy as np
import pytest

from app.control import CellController
from app.drivers.simulated_servo import simulated_drivers
from app.learning import PreferenceMemory
from app.loop.joystick import JoystickError, JoystickInput
from app.loop.learning_camera import LearningCamera, ZoomParameters

TOOL = "laser_vibrometer"


@pytest.fixture
def camera(cell):
    cell.select_tool(TOOL)
    fr, gr = simulated_drivers(cell, 0.01)
    return LearningCamera(CellController(cell, fr, gr, 0.01), PreferenceMemory(), ZoomParameters())


def test_an_empty_memory_commands_the_nominal_zoom(camera):
    report = camera.tick(JoystickInput(deadman=True), "ada", TOOL)
    assert report.learned_offset == 0.0 and report.commanded == 1.0 and not report.trained


def test_training_happens_only_on_policy_ticks_and_follows_the_joystick(camera):
    reports = [camera.tick(JoystickInput(zoom=-1.0, deadman=True), "ada", TOOL) for _ in range(30)]
    assert [r.policy_tick for r in reports[:11]] == [True] + [False] * 9 + [True]
    assert all(r.trained == r.policy_tick for r in reports)
    assert reports[0].error == pytest.approx(-0.02)  # j · maxChange
    assert camera.memory.calc("ada", TOOL, reports[-1].position) < 0.0
    assert camera.memory.calc("bob", TOOL, reports[-1].position) == 0.0, "per operator"


def test_small_deflections_inside_err_threshold_are_not_learned(camera):
    for _ in range(30):
        camera.tick(JoystickInput(zoom=0.05, deadman=True), "ada", TOOL)  # 1 mm < 2 mm
    assert camera.memory.keys() == []


def test_the_desired_zoom_never_leaves_the_limits(camera):
    zoom = camera.zoom
    for _ in range(2000):
        report = camera.tick(JoystickInput(zoom=-1.0, deadman=True), "ada", TOOL)
        assert zoom.minimum <= report.desired <= zoom.maximum
        assert zoom.minimum <= report.commanded <= zoom.maximum
    assert report.commanded == pytest.approx(zoom.minimum, abs=0.02)


def test_no_learning_and_no_motion_when_not_allowed(camera):
    before = camera.controller.read_state().q.copy()
    for _ in range(30):
        camera.tick(JoystickInput(x=1.0, zoom=-1.0, deadman=True), "ada", TOOL, move=False, learn=False)
    assert camera.memory.keys() == []
    np.testing.assert_allclose(camera.controller.read_state().q, before, atol=1e-12)


@pytest.mark.parametrize(
    "bad", [{"x": float("nan")}, {"zoom": 1.5}, {"y": float("inf")}, {"z": "1"}, {"yaw": True}]
)
def test_joystick_input_outside_its_range_is_refused(bad):
    with pytest.raises(JoystickError):
        JoystickInput(**bad)
