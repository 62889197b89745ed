"""The GR's clearance monitor keeps the real tool off the structure and the FR.

The jog is driven at full deflection into the structure's face and into the FR's camera
body; at every tick the clearance of the tool is measured by coal on a cylinder built
here from the URDF's ``tool`` frame (yourdfpy) and ``robots/cell.toml``, against the
structure's and the FR's collision bodies built the same way: none of it from
:class:`CellModel`, so a body the model misplaces cannot hide a contact.
"""

from __future__ import annotations

import numpy as np
import pytest
from support.independent_geometry import collision_bodies, distance, tool_body, tool_ends

from app.control import CellController

HOLD = 1e-3  # [m] how far under the stop distance the tool may end (one tick's travel is 2.5 mm)


def gr_joints(controller: CellController) -> dict[str, float]:
    """The GR's measured joints by name."""
    cell = controller.cell
    return dict(zip(cell.gr.joint_names, controller.configuration.robot_q(cell.gr), strict=True))


def fr_joints(controller: CellController) -> dict[str, float]:
    """The FR's measured joints by name."""
    cell = controller.cell
    return dict(zip(cell.fr.joint_names, controller.configuration.robot_q(cell.fr), strict=True))


def tool_clearance(controller: CellController, tool: str, robot: str) -> float:
    """Least coal distance [m] of the real tool to ``robot``'s bodies ("structure" or the FR)."""
    joints = fr_joints(controller) if robot == "floor_robot" else {}
    body = tool_body(tool, gr_joints(controller))
    return min(distance(body, other) for other in collision_bodies(robot, joints))


def jog(
    controller: CellController, axes, ticks: int, tool: str, robot: str, move_fr: bool = True
) -> tuple[float, float]:
    """Jog ``ticks`` ticks; the least real clearance [m] and the last tool speed [m/s]."""
    least, speed = np.inf, np.inf
    for _ in range(ticks):
        step = controller.step(np.asarray(axes, dtype=float), 1.0, move_fr=move_fr)
        least = min(least, tool_clearance(controller, tool, robot))
        speed = float(np.linalg.norm(step.tool_velocity))
    return least, speed


@pytest.mark.slow
@pytest.mark.parametrize("tool", ["laser_vibrometer", "gripper", "inspection_probe"])
@pytest.mark.parametrize("direction", [(1, 0, 0), (1, 1, 0), (1, -1, 0)])
def test_jog_into_the_structure_stops_before_the_real_tool_touches(controller, tool, direction):
    """Straight at the face (pipe), and at the valves' bodies on either side."""
    stop = controller.jog.parameters.stop_distance
    slow = controller.jog.parameters.slow_distance
    try:
        controller.select_tool(tool)
        least, speed = jog(controller, (*direction, 0.0), 800, tool, "structure")
    finally:
        controller.select_tool("laser_vibrometer")
    assert least < slow, "the tool never came near the structure: the monitor was not tested"
    assert least >= stop - HOLD, f"the real {tool} came within {least:.4f} m of the structure"
    assert speed < 1e-3, "it stops instead of pushing on"


@pytest.mark.slow
@pytest.mark.parametrize("tool", ["laser_vibrometer", "gripper", "inspection_probe"])
def test_jog_into_the_fr_camera_stops_before_the_real_tool_touches(controller, tool):
    """The tool backed off the structure, turned toward the FR's camera and driven at it,
    the FR held still (so that the GR's monitor alone must keep them apart)."""
    stop = controller.jog.parameters.stop_distance
    slow = controller.jog.parameters.slow_distance
    try:
        controller.select_tool(tool)
        jog(controller, (-1.0, 0.0, 0.0, 0.0), 100, tool, "floor_robot", move_fr=False)  # 0.25 m
        jog(controller, (0.0, 0.0, 0.0, -1.0), 380, tool, "floor_robot", move_fr=False)  # 109°
        camera = next(
            b for b in collision_bodies("floor_robot", fr_joints(controller)) if b.link == "camera_body"
        )
        _, point = tool_ends(tool, gr_joints(controller))
        toward = camera.world[:3, 3] - point
        toward /= np.linalg.norm(toward)
        least, speed = jog(controller, (*toward, 0.0), 1200, tool, "floor_robot", move_fr=False)
    finally:
        controller.select_tool("laser_vibrometer")
    assert least < slow, "the tool never came near the FR: the monitor was not tested"
    assert least >= stop - HOLD, f"the real {tool} came within {least:.4f} m of the FR"
    assert speed < 1e-3, "it stops instead of pushing on"
