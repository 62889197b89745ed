"""The FR keeps its clearance when the GR comes at it, and keeps watching."""

from __future__ import annotations

import numpy as np
import pytest

from app.control.tool_course import axes_toward


@pytest.mark.slow
def test_gr_driven_at_the_camera_never_breaks_either_clearance(controller):
    cell = controller.cell
    fr_stop = controller.camera.parameters.stop_distance
    gr_stop = controller.jog.parameters.stop_distance
    for _ in range(300):
        controller.step(np.zeros(4), 0.5, move_gr=False)
    influence = controller.camera.parameters.influence_distance
    least_fr, least_gr, repelled = np.inf, np.inf, 0
    for target in ("fr_a3", "fr_a5"):  # the elbow, then the wrist
        joint = cell.model.getJointId(target)
        for _ in range(800):  # 8 s of the operator jogging the tool at the FR
            configuration = controller.configuration
            goal = configuration.data.oMi[joint].translation.copy()
            tool = configuration.frame_position(cell.tool_frame)
            step = controller.step(axes_toward(tool, goal, speed=0.25, max_speed=0.25), 0.5)
            least_fr = min(least_fr, step.fr_clearance)
            least_gr = min(least_gr, step.gr_clearance)
            repelled += step.fr_clearance < influence
    assert least_fr >= fr_stop - 1e-4
    assert least_gr >= gr_stop - 1e-4
    assert repelled > 100, "the scenario must bring the FR inside level (a)"
