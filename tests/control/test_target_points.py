"""The camera follows whichever GR point it is told to: the tool, the wrist or the flange.

The expected point comes from a forward-kinematics pass of its own (every frame, on fresh
pinocchio data), not from the configuration the controller keeps, so a frame the
controller forgets to update shows up as a stale target.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from app.control import CameraControlParameters, CellController
from app.control.tool_course import axes_toward
from app.drivers.simulated_servo import simulated_drivers

CONTROL_PERIOD = 0.01  # [s], the service's default 100 Hz
FRAMES = {"tool": "tool", "wrist": "gr_link_5", "flange": "gr_flange"}


def _world_position(cell, q: np.ndarray, frame_name: str) -> np.ndarray:
    data = cell.model.createData()
    pin.framesForwardKinematics(cell.model, data, q)
    return np.array(data.oMf[cell.model.getFrameId(frame_name)].translation)


@pytest.mark.parametrize("target_point", ["tool", "wrist", "flange"])
def test_the_camera_points_at_the_chosen_target_as_the_gr_moves(cell, target_point):
    cell.select_tool("laser_vibrometer")
    fr, gr = simulated_drivers(cell, CONTROL_PERIOD)
    controller = CellController(
        cell, fr, gr, CONTROL_PERIOD, CameraControlParameters(target_point=target_point)
    )
    goal = np.array(cell.description.locations["B"].position)
    positions = []
    for _ in range(600):  # 6 s: the GR travels toward B, then the camera settles
        tool = controller.configuration.frame_position(cell.tool_frame)
        axes = axes_toward(tool, goal, speed=0.25, max_speed=0.25, slow_radius=0.02)
        step = controller.step(axes, 1.0)
        q = np.concatenate([step.fr_q, step.gr_q])
        expected = _world_position(cell, q, FRAMES[target_point])
        np.testing.assert_allclose(step.target_position, expected, atol=1e-9)
        positions.append(expected)
    travelled = np.linalg.norm(positions[-1] - positions[0])
    assert travelled > 0.2, f"the {target_point} point moved only {travelled:.3f} m"
    for _ in range(300):
        step = controller.step(np.zeros(4), 1.0, move_gr=False)
    assert step.pointing_error_deg < 0.5
    assert step.zoom_distance == pytest.approx(1.0, abs=0.01)
    camera_to_target = step.target_position - step.camera_position
    along = camera_to_target / np.linalg.norm(camera_to_target)
    assert float(along @ step.camera_direction) > np.cos(np.radians(0.5))
