"""The camera keeps the GR tool in view while the GR moves, and degrades gracefully."""

from __future__ import annotations

import numpy as np
import pytest

from app.control.tool_course import axes_toward, drive_tool_to


def _settle(controller, zoom, steps=300):
    for _ in range(steps):
        step = controller.step(np.zeros(4), zoom, move_gr=False)
    return step


@pytest.mark.slow
def test_pointing_stays_within_2_degrees_while_gr_moves_at_quarter_metre_per_second(controller):
    cell = controller.cell
    locations = cell.description.locations
    course = [locations[n].position for n in ("A", "B", "C", "B", "A", "C", "A")]
    drive_tool_to(controller, np.array(course[0]))
    _settle(controller, 1.0)
    worst, speeds = 0.0, []
    for goal in course[1:]:
        goal = np.array(goal)
        for _ in range(2000):
            tool = controller.configuration.frame_position(cell.tool_frame)
            if np.linalg.norm(goal - tool) < 1e-3:
                break
            axes = axes_toward(tool, goal, speed=0.25, max_speed=0.25, slow_radius=0.02)
            step = controller.step(axes, 1.0)
            worst = max(worst, step.pointing_error_deg)
            speeds.append(np.linalg.norm(step.tool_velocity))
    assert max(speeds) == pytest.approx(0.25, abs=0.01), "the course must reach 0.25 m/s"
    assert worst < 2.0, f"pointing error reached {worst:.2f}°"


def test_unreachable_zoom_keeps_pointing_without_oscillation_or_limit_crossing(controller):
    cell = controller.cell
    drive_tool_to(controller, np.array(cell.description.locations["B"].position))
    history = []
    for _ in range(800):
        step = controller.step(np.zeros(4), 4.0, move_gr=False)  # far beyond the FR's reach
        history.append(step)
        assert np.all(step.fr_q >= cell.fr.lower) and np.all(step.fr_q <= cell.fr.upper)
    distances = np.array([s.zoom_distance for s in history])
    tail = history[-200:]
    assert max(s.pointing_error_deg for s in tail) < 0.5
    assert distances[-1] > distances[0] + 0.3, "best effort: the camera backs away"
    # No oscillation: the distance never shrinks once the camera backs away, and it settles.
    assert np.all(np.diff(distances[50:]) > -1e-4)
    assert np.ptp(distances[-100:]) < 1e-3
    assert max(np.abs(s.fr_velocity).max() for s in history[-50:]) < 1e-2
    margin = controller.camera.parameters.joint_margin
    q = history[-1].fr_q
    assert np.all(q >= cell.fr.lower + margin - 1e-6) and np.all(q <= cell.fr.upper - margin + 1e-6)


def test_too_short_zoom_stops_short_of_the_tool(controller):
    cell = controller.cell
    drive_tool_to(controller, np.array(cell.description.locations["C"].position))
    stop = controller.camera.parameters.stop_distance
    least, engaged = np.inf, 0
    for _ in range(600):
        step = controller.step(np.zeros(4), 0.05, move_gr=False)  # inside the tool itself
        least = min(least, step.fr_clearance)
        engaged += step.active_constraints > 0 or step.fr_monitor_scale < 1.0
    assert least >= stop
    assert engaged > 0, "levels (b) or (c) must have held the camera off"
    assert step.pointing_error_deg < 1.0, "pointing is kept while the distance is held off"
