"""The GR jog: moves as the axes ask, holds orientation, never drives into the structure."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest


def test_jog_moves_the_tool_along_the_axes_at_the_capped_speed(controller):
    cell = controller.cell
    start_rotation = controller.configuration.frame_pose(cell.tool_frame).rotation.copy()
    start = controller.configuration.frame_position(cell.tool_frame)
    for _ in range(100):  # 1 s
        step = controller.step(np.array([0.0, 1.0, 0.0, 0.0]), 1.0)
    end = controller.read_state().frame_position(cell.tool_frame)
    moved = end - start
    assert moved[1] == pytest.approx(0.25, abs=0.01)
    assert np.linalg.norm(moved[[0, 2]]) < 2e-3
    assert np.linalg.norm(step.tool_velocity) <= 0.25 + 1e-9
    rotation = controller.configuration.frame_pose(cell.tool_frame).rotation
    assert np.degrees(np.linalg.norm(pin.log3(rotation @ start_rotation.T))) < 0.5


def test_diagonal_deflection_is_capped_at_the_reduced_speed(controller):
    for _ in range(30):
        step = controller.step(np.array([-1.0, 1.0, 1.0, 0.0]), 1.0)
        assert np.linalg.norm(step.tool_velocity) <= 0.25 + 1e-9


def test_yaw_axis_turns_the_tool_about_world_z(controller):
    cell = controller.cell
    before = controller.configuration.frame_pose(cell.tool_frame).rotation.copy()
    for _ in range(100):
        controller.step(np.array([0.0, 0.0, 0.0, 0.5]), 1.0)
    after = controller.read_state().frame_pose(cell.tool_frame).rotation
    turn = pin.log3(after @ before.T)
    assert turn[2] == pytest.approx(0.25, abs=0.02)  # 0.5 × 0.5 rad/s × 1 s
    assert np.linalg.norm(turn[:2]) < 0.01


@pytest.mark.parametrize("direction", [(1, 0, 0), (1, 0, -1), (1, 1, 0), (0, 0, -1)])
def test_jog_never_drives_the_gr_into_the_structure(controller, direction):
    stop = controller.jog.parameters.stop_distance
    axes = np.array([*direction, 0.0], dtype=float)
    least = np.inf
    for _ in range(800):  # 8 s of full deflection toward the structure
        step = controller.step(axes, 1.0)
        least = min(least, step.gr_clearance)
    assert least >= stop - 1e-4, f"GR came within {least:.4f} m"
    assert np.linalg.norm(step.tool_velocity) < 1e-3, "it stops instead of pushing on"


def test_backing_off_from_the_structure_is_allowed(controller):
    for _ in range(800):
        controller.step(np.array([1.0, 0.0, 0.0, 0.0]), 1.0)
    step = controller.step(np.array([-1.0, 0.0, 0.0, 0.0]), 1.0)
    assert step.tool_velocity[0] < -0.2


def tool_axis_angles(rotation: np.ndarray) -> tuple[float, float]:
    """Heading about world z and elevation above the horizontal [rad] of the tool's axis."""
    axis = rotation[:, 2]
    return float(np.arctan2(axis[1], axis[0])), float(np.arcsin(np.clip(axis[2], -1.0, 1.0)))


def test_pitch_axis_tilts_the_tool_up_about_the_horizontal(controller):
    cell = controller.cell
    before = controller.configuration.frame_pose(cell.tool_frame)
    heading0, elevation0 = tool_axis_angles(before.rotation)
    point0 = before.translation.copy()
    for _ in range(100):
        controller.step(np.array([0.0, 0.0, 0.0, 0.0, 0.5]), 1.0)
    after = controller.read_state().frame_pose(cell.tool_frame)
    heading, elevation = tool_axis_angles(after.rotation)
    assert elevation - elevation0 == pytest.approx(0.25, abs=0.02)  # 0.5 × 0.5 rad/s × 1 s
    assert abs(heading - heading0) < 0.01
    assert np.linalg.norm(after.translation - point0) < 3e-3, "the tool point stays put"


def test_yaw_and_pitch_together_aim_the_tool(controller):
    cell = controller.cell
    heading0, elevation0 = tool_axis_angles(controller.configuration.frame_pose(cell.tool_frame).rotation)
    for _ in range(100):
        controller.step(np.array([0.0, 0.0, 0.0, 0.6, -0.6]), 1.0)
    heading, elevation = tool_axis_angles(controller.read_state().frame_pose(cell.tool_frame).rotation)
    assert heading - heading0 == pytest.approx(0.3, abs=0.03)
    assert elevation - elevation0 == pytest.approx(-0.3, abs=0.03)


def test_four_axes_still_mean_no_pitch(controller):
    cell = controller.cell
    _, elevation0 = tool_axis_angles(controller.configuration.frame_pose(cell.tool_frame).rotation)
    for _ in range(50):
        controller.step(np.array([0.0, 0.5, 0.0, 0.5]), 1.0)
    _, elevation = tool_axis_angles(controller.read_state().frame_pose(cell.tool_frame).rotation)
    assert abs(elevation - elevation0) < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("pitch", [1.0, -1.0])
def test_pitching_on_and_on_stays_within_the_joint_limits(controller, pitch):
    """Held at full pitch for 8 s (4 rad asked for): the wrist runs into its limits and
    stops short of them, never past them, and the GR keeps its clearances."""
    cell = controller.cell
    limits = controller.jog.limits
    for _ in range(800):
        step = controller.step(np.array([0.0, 0.0, 0.0, 0.3, pitch]), 1.0)
        q = controller.configuration.robot_q(cell.gr)
        assert np.all(q >= limits.lower - 1e-9) and np.all(q <= limits.upper + 1e-9)
        assert step.gr_clearance >= controller.jog.parameters.stop_distance - 1e-4
    _, elevation = tool_axis_angles(controller.configuration.frame_pose(cell.tool_frame).rotation)
    assert pitch * elevation > 0.5, "the tool did turn a long way in pitch"
