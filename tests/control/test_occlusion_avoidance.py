"""Occlusion avoidance: the camera keeps the tool point in sight while the GR turns it.

The issue's case: the GR turns its tool through a full yaw (372° in 13 s) at a location
while the camera tracks at 1.0 m. Without the level the tool point hides behind its own
changer and arm; with it, the camera moves in the null space of pointing and keeps the
line of sight clear, without breaching a collision level or losing the pointing.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.control import CameraControlParameters, CellController
from app.control.sight_level import SightAvoidanceLevel
from app.control.sight_rows import sight_rows
from app.control.tool_course import drive_tool_to
from app.drivers.simulated_servo import simulated_drivers
from app.kinematics import CellConfiguration
from app.kinematics.line_of_sight import LineOfSightQuery

TURN_TICKS = 1300  # 13 s at 100 Hz: a full yaw at 0.5 rad/s and some
PERIOD = 0.01  # [s]


def turn_at(cell, place: str, avoidance: bool) -> dict[str, np.ndarray]:
    """Drive the tool to ``place``, settle, then yaw at full deflection; per-tick figures."""
    cell.select_tool("laser_vibrometer")
    fr, gr = simulated_drivers(cell, PERIOD)
    controller = CellController(cell, fr, gr, PERIOD, CameraControlParameters(sight_avoidance=avoidance))
    goal = np.array(cell.description.locations[place].position)
    assert drive_tool_to(controller, goal, move_fr=True) < 1e-3
    for _ in range(300):
        controller.step(np.zeros(4), 1.0)
    steps = [controller.step(np.array([0.0, 0.0, 0.0, 1.0]), 1.0) for _ in range(TURN_TICKS)]
    return {
        "visible": np.array([s.visible for s in steps]),
        "sight": np.array([s.los_clearance_m for s in steps]),
        "pointing": np.array([s.pointing_error_deg for s in steps]),
        "fr": np.array([s.fr_clearance for s in steps]),
        "gr": np.array([s.gr_clearance for s in steps]),
        "stop": np.array(
            [controller.camera.parameters.stop_distance, controller.jog.parameters.stop_distance]
        ),
    }


@pytest.mark.slow
@pytest.mark.parametrize("place", ["A", "C"])
def test_full_yaw_keeps_the_tool_in_sight_with_avoidance(cell, place):
    off = turn_at(cell, place, avoidance=False)
    on = turn_at(cell, place, avoidance=True)
    assert (~off["visible"]).sum() >= 10, "the case must hide the tool without the level"
    assert on["visible"].mean() >= 0.999
    assert on["sight"].min() > 0.0
    assert np.percentile(on["pointing"], 99) <= 2.0
    camera_stop, jog_stop = on["stop"]
    assert on["fr"].min() >= camera_stop - 1e-4
    assert on["gr"].min() >= jog_stop - 1e-4


def test_clearance_rate_rows_predict_the_measured_change(cell):
    """ċ = row · q̇_FR + ċ_ff, checked against the clearance measured after a small step of
    both robots (the camera-side end moved by the FR, the tool point and GR bodies by the GR)."""
    cell.select_tool("laser_vibrometer")
    q = cell.neutral()
    q[cell.gr.q_slice.start + 3] = np.radians(100.0)  # the changer 1–2 cm off the line
    config = CellConfiguration(cell, q)
    query = LineOfSightQuery(cell)
    sight = query.measure(config)
    assert 0.0 < sight.clearance < 0.05 and sight.nearest.joint != 0
    rng = np.random.default_rng(3)
    fr_velocity = rng.normal(0.0, 0.3, cell.fr.dof)
    gr_velocity = rng.normal(0.0, 0.3, cell.gr.dof)
    tool_velocity = config.frame_jacobian(cell.tool_frame, cell.gr)[:3] @ gr_velocity
    row = sight_rows(config, cell, sight, gr_velocity, tool_velocity, 0.15)[0]
    predicted = row.row @ fr_velocity + row.feed_forward
    step = 1e-5  # [s]
    moved = q.copy()
    moved[cell.fr.q_slice] += fr_velocity * step
    moved[cell.gr.q_slice] += gr_velocity * step
    after = query.measure(CellConfiguration(cell, moved))
    assert after.nearest.body == sight.nearest.body
    measured = (after.clearance - sight.clearance) / step
    assert measured == pytest.approx(predicted, rel=0.02, abs=1e-4)


def test_the_rate_bound_lets_the_margin_be_approached_but_not_crossed():
    level = SightAvoidanceLevel(margin=0.03, activation=0.06, influence=0.15, gain=0.2, approach_speed=0.1)
    assert level.minimum_rate(0.06) == pytest.approx(-0.1)
    assert level.minimum_rate(0.045) == pytest.approx(-0.05)
    assert level.minimum_rate(0.03) == pytest.approx(0.0)
    assert level.minimum_rate(0.0) > 0.0  # pushed back out from under the margin
    with pytest.raises(ValueError):
        SightAvoidanceLevel(margin=0.06, activation=0.03, influence=0.15, gain=0.2, approach_speed=0.1)


def test_switched_off_the_controller_has_no_sight_level(cell):
    fr, gr = simulated_drivers(cell, PERIOD)
    off = CellController(cell, fr, gr, PERIOD, CameraControlParameters(sight_avoidance=False))
    assert off.camera.tasks.sight is None
    step = off.step(np.zeros(4), 1.0)
    assert step.los_measured, "switched off, the line of sight is still measured and reported"
    assert step.visible == (step.los_in_view and step.los_clearance_m > 0.0)


def test_a_step_reports_the_nearest_body_of_the_line_of_sight(cell):
    """GR turned so that its tool changer is 1–2 cm off the line: the step carries the
    clearance, the nearest body with its witness points, and no blockers."""
    from app.drivers.simulated_servo import SimulatedServo

    cell.select_tool("laser_vibrometer")
    q = cell.neutral()
    q[cell.gr.q_slice.start + 3] = np.radians(100.0)
    fr, _ = simulated_drivers(cell, PERIOD)
    robot = cell.gr
    gr = SimulatedServo(robot.lower, robot.upper, robot.velocity_limit, PERIOD, q[robot.q_slice])
    step = CellController(cell, fr, gr, PERIOD).step(np.zeros(4), 1.0)
    nearest = step.los_nearest
    assert step.los_measured and nearest is not None
    assert nearest.body == "tool_changer"
    assert nearest.distance == step.los_clearance_m and 0.0 < step.los_clearance_m < 0.05
    assert np.linalg.norm(nearest.point_sight - nearest.point_body) == pytest.approx(
        nearest.distance, abs=1e-6
    )
    assert step.los_blockers == ()
