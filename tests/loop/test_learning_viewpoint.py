"""Algorithm 1 for the viewpoint: corrections, training, retrieval at a place, limits, and
an empty memory that leaves the camera exactly as the controller without the task."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from app.control import CellController
from app.control.tool_course import axes_toward
from app.drivers.simulated_servo import simulated_drivers
from app.learning import MRANError, PreferenceMemory
from app.learning.presets import preset_parameters
from app.loop.joystick import JoystickError, JoystickInput
from app.loop.learning_camera import LearningCamera, ViewpointParameters

TOOL = "laser_vibrometer"
PLACE_B = np.array([1.95, 0.3, 1.0])  # [m] in the GR's work volume
PLACE_C = np.array([1.9, -0.35, 0.8])


def _camera(cell, memory=None) -> LearningCamera:
    cell.select_tool(TOOL)
    fr, gr = simulated_drivers(cell, 0.01)
    return LearningCamera(
        CellController(cell, fr, gr, 0.01), memory or PreferenceMemory(params=preset_parameters("product"))
    )


def _drive(camera: LearningCamera, goal: np.ndarray, ticks: int = 400, **axes) -> list:
    controller = camera.controller
    max_speed = controller.jog.parameters.max_speed
    reports = []
    for _ in range(ticks):
        tool = controller.configuration.frame_position(controller.cell.tool_frame)
        x, y, z, yaw = axes_toward(tool, goal, speed=0.25, max_speed=max_speed)
        joystick = JoystickInput(x=x, y=y, z=z, yaw=yaw, deadman=True, **axes)
        reports.append(camera.tick(joystick, "ada", TOOL))
    return reports


def test_an_empty_memory_moves_the_fr_exactly_as_the_controller_without_the_task(cell):
    learning = _camera(cell)
    plain = _camera(cell)
    plain.controller.camera.tasks = replace(plain.controller.camera.tasks, viewpoint=None)
    a = [r.cell for goal in (PLACE_B, PLACE_C) for r in _drive(learning, goal, 300)]
    b = [r.cell for goal in (PLACE_B, PLACE_C) for r in _drive(plain, goal, 300)]
    fr_a = np.array([np.concatenate([s.fr_q, s.fr_velocity]) for s in a])
    fr_b = np.array([np.concatenate([s.fr_q, s.fr_velocity]) for s in b])
    assert np.array_equal(fr_a, fr_b), "bit for bit"
    assert all(s.viewpoint_offset == (0.0, 0.0) for s in a)
    assert learning.memory.keys() == []


def test_a_correction_trains_each_policy_tick_with_the_zoom_dead_band(cell):
    camera = _camera(cell)
    reports = _drive(camera, PLACE_B, 30, view_azimuth=1.0, view_elevation=0.05)
    policy = [r for r in reports if r.policy_tick]
    assert len(policy) == 3
    assert all(r.view_trained == (True, False) for r in policy), "|0.05·0.02| is in the dead band"
    assert not any(r.trained for r in reports), "the zoom was not touched"
    assert policy[0].view_error == pytest.approx((0.02, 0.001))  # j · maxChange
    assert camera.memory.revision("ada", TOOL) == 3, "one training per policy tick"
    assert all(not any(r.view_trained) for r in reports if not r.policy_tick)


def test_a_taught_viewpoint_is_retrieved_at_its_place(cell):
    camera = _camera(cell)
    _drive(camera, PLACE_B, 400)  # arrive
    # Teach at B: 4 s of full left azimuth and 2 s of full down elevation (at rest). Each
    # policy tick's EKF step goes about half of err (0.02 rad) toward the target, as the zoom's.
    teach = _drive(camera, PLACE_B, 400, view_azimuth=1.0)
    teach += _drive(camera, PLACE_B, 200, view_elevation=-1.0)
    taught = teach[-1].view_desired
    assert taught[0] > 0.3 and taught[1] < -0.15
    away = _drive(camera, PLACE_C, 500)
    assert np.linalg.norm(away[-1].position - PLACE_C) < 0.01
    assert max(abs(a) for a in away[-1].view_commanded) < 0.01, "0.7 m away: not B's viewpoint"
    back = _drive(camera, PLACE_B, 500)
    assert np.linalg.norm(back[-1].position - PLACE_B) < 0.01
    # Within one policy tick of full correction (max_change, 0.02 rad = 1.1°): the
    # operator's own resolution; the 1 cm of the return changes the unit's response by
    # (0.01/0.2)² = 0.25 %.
    assert back[-1].view_commanded == pytest.approx(taught, abs=0.02)
    assert back[-1].cell.viewpoint_offset == pytest.approx(taught, abs=math.radians(2.0))
    assert back[-1].cell.pointing_error_deg < 1.0


def test_the_commanded_angles_are_held_within_their_limits(cell):
    limits = ViewpointParameters()
    camera = _camera(cell)
    _drive(camera, PLACE_B, 400)
    p = camera.controller.read_state().frame_position(cell.tool_frame)
    camera.memory.train("ada", TOOL, p, None, azimuth=-1.5, elevation=1.0)  # an imported memory
    assert camera.memory.calc_viewpoint("ada", TOOL, p) == pytest.approx((-1.5, 1.0))
    revision = camera.memory.revision("ada", TOOL)
    reports = _drive(camera, PLACE_B, 300, view_azimuth=-1.0, view_elevation=1.0)
    for r in reports:
        assert r.view_commanded == pytest.approx((-limits.max_azimuth, limits.max_elevation))
        assert r.view_desired == r.view_commanded and r.view_trained == (False, False)
    assert camera.memory.revision("ada", TOOL) == revision, "never taught past the limits"
    step = reports[-1].cell
    assert step.fr_clearance >= camera.controller.camera.parameters.stop_distance
    assert step.pointing_error_deg < 1.0


def test_non_finite_viewpoint_input_is_refused_and_changes_nothing(cell):
    for value in (math.nan, math.inf, 1.5):
        with pytest.raises(JoystickError):
            JoystickInput(view_azimuth=value)
        with pytest.raises(JoystickError):
            JoystickInput(view_elevation=value)
    memory = PreferenceMemory()
    for bad in ({"azimuth": math.nan}, {"elevation": math.inf}, {"azimuth": 0.1, "elevation": math.nan}):
        with pytest.raises(MRANError):
            memory.train("ada", TOOL, [1.9, 0.0, 1.0], None, **bad)
    with pytest.raises(MRANError):
        memory.train("ada", TOOL, [1.9, math.nan, 1.0], None, azimuth=0.1)
    with pytest.raises(MRANError):
        memory.train("ada", TOOL, [1.9, 0.0, 1.0], None)  # nothing to learn
    assert memory.keys() == [] and memory.revision("ada", TOOL) == 0
    with pytest.raises(MRANError):
        memory.calc_viewpoint("ada", TOOL, [math.nan, 0.0, 1.0])
