"""The viewpoint task turns the camera about the tool point by the commanded angles,
measured on the real pinocchio model, and is absent (today's controller) without them."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from app.control import CellController
from app.control.errors import ControlError
from app.control.tool_course import axes_toward
from app.control.viewpoint_task import direction_angles
from app.drivers.simulated_servo import simulated_drivers

ZOOM = 1.0  # [m]
SETTLE = 300  # ticks (3 s at 100 Hz)


def _angles(controller: CellController) -> tuple[float, float]:
    """(azimuth, elevation) [rad] of the tool-to-camera direction, from pinocchio's poses."""
    configuration = controller.read_state()
    camera = configuration.frame_pose(controller.cell.camera_frame).translation
    tool = configuration.frame_position(controller.cell.tool_frame)
    w = (camera - tool) / np.linalg.norm(camera - tool)
    return math.atan2(w[1], w[0]), math.asin(w[2])


def _settled(controller: CellController, viewpoint=None, ticks: int = SETTLE):
    step = None
    for _ in range(ticks):
        step = controller.step(np.zeros(5), ZOOM, move_gr=False, viewpoint=viewpoint)
    return step


@pytest.mark.parametrize("command", [(0.3, 0.0), (0.0, 0.2), (-0.25, -0.15), (0.3, 0.2)])
def test_the_camera_turns_about_the_tool_by_the_commanded_angles(controller, command):
    _settled(controller)
    start = _angles(controller)
    step = _settled(controller, command, 800)
    after = _angles(controller)
    turned = (after[0] - start[0], after[1] - start[1])
    # 0.5° of 17°: the other levels' motion of the nominal view meanwhile (none moves here)
    assert turned == pytest.approx(command, abs=math.radians(0.5))
    assert step.viewpoint_offset == pytest.approx(command, abs=math.radians(0.1))
    final = controller.step(np.zeros(5), ZOOM, move_gr=False, move_fr=False)
    assert final.pointing_error_deg < 0.1, "pointing keeps its priority"
    assert abs(final.zoom_distance - ZOOM) < 2e-3, "the zoom keeps the distance"
    assert final.fr_clearance > controller.camera.parameters.constraint_distance


def test_the_camera_comes_back_to_the_nominal_view_and_the_task_is_removed(controller):
    _settled(controller)
    start = _angles(controller)
    _settled(controller, (0.3, 0.15), 800)
    step = _settled(controller, None, 800)
    assert step.viewpoint_offset == (0.0, 0.0), "settled: removed"
    assert _angles(controller) == pytest.approx(start, abs=math.radians(0.2))


def test_direction_angles_match_the_definition():
    camera, tool = np.array([1.0, 1.0, 2.0]), np.array([1.0, 0.0, 1.0])
    assert direction_angles(camera, tool) == pytest.approx((math.pi / 2, math.pi / 4))


def _trajectory(controller: CellController, viewpoint_kwarg: bool) -> np.ndarray:
    goals = [np.array([1.95, 0.3, 1.0]), np.array([1.9, -0.35, 0.8])]
    rows = []
    max_speed = controller.jog.parameters.max_speed
    for goal in goals:
        for _ in range(250):
            tool = controller.configuration.frame_position(controller.cell.tool_frame)
            axes = np.append(axes_toward(tool, goal, speed=0.25, max_speed=max_speed), 0.3)
            kwargs = {"viewpoint": None} if viewpoint_kwarg else {}
            step = controller.step(axes, ZOOM, **kwargs)
            rows.append(np.concatenate([step.fr_q, step.fr_velocity]))
    return np.array(rows)


def test_without_a_viewpoint_the_controller_is_todays_bit_for_bit(cell):
    fr, gr = simulated_drivers(cell, 0.01)
    with_code = CellController(cell, fr, gr, 0.01)
    fr, gr = simulated_drivers(cell, 0.01)
    without = CellController(cell, fr, gr, 0.01)
    without.camera.tasks = replace(without.camera.tasks, viewpoint=None)  # the task absent
    a, b = _trajectory(with_code, True), _trajectory(without, False)
    assert np.array_equal(a, b)


@pytest.mark.parametrize("bad", [(math.nan, 0.0), (0.0, math.inf), (0.1,)])
def test_a_non_finite_viewpoint_is_refused_before_anything_moves(controller, bad):
    _settled(controller, None, 50)
    before = controller.read_state().robot_q(controller.cell.fr).copy()
    with pytest.raises(ControlError):
        controller.step(np.zeros(5), ZOOM, viewpoint=bad)
    assert np.array_equal(controller.read_state().robot_q(controller.cell.fr), before)
    assert controller.camera.viewpoint_offset == (0.0, 0.0)
