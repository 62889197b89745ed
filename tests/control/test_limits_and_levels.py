"""Velocity limits, the three collision levels and the simulated servo, one by one."""

from __future__ import annotations

import numpy as np
import pytest

from app.control import CameraControlParameters, ControlError
from app.control.clearance_monitor import ClearanceMonitor
from app.control.distance_constraint import DistanceConstraintLevel
from app.control.joint_limit_weighting import JointLimitWeighting
from app.control.proximity_points import ProximityRow
from app.control.repulsion import RepulsionLevel
from app.control.velocity_limits import VelocityLimits
from app.drivers.simulated_servo import SimulatedServo

DT = 0.01


def _limits(**kw):
    defaults = dict(margin=0.1, cartesian_speed_cap=0.25, max_increment=0.02)
    defaults.update(kw)
    return VelocityLimits(np.full(3, -1.0), np.full(3, 1.0), np.full(3, 1.5), **defaults)


def test_joint_pushed_at_its_limit_stops_at_the_margin():
    limits = _limits()
    q = np.zeros(3)
    for _ in range(500):
        q = q + limits.apply(q, np.array([5.0, 0.0, -5.0]), None, DT, None) * DT
    assert q[0] <= 0.9 + 1e-9 and q[0] > 0.89
    assert q[2] >= -0.9 - 1e-9 and q[2] < -0.89


def test_joint_past_its_margin_may_only_move_back():
    limits = _limits()
    q = np.array([0.95, 0.0, 0.0])
    assert limits.apply(q, np.array([1.0, 0.0, 0.0]), None, DT, None)[0] == 0.0
    assert limits.apply(q, np.array([-1.0, 0.0, 0.0]), None, DT, None)[0] < 0.0


def test_speed_scaling_keeps_the_direction():
    limits = _limits(max_increment=1.0)
    command = np.array([3.0, 1.5, -0.75])
    limited = limits.apply(np.zeros(3), command, None, DT, None)
    assert np.abs(limited).max() == pytest.approx(1.5)
    np.testing.assert_allclose(limited / np.linalg.norm(limited), command / np.linalg.norm(command))


def test_max_increment_bounds_each_joint_step():
    limits = _limits(max_increment=0.005)
    limited = limits.apply(np.zeros(3), np.array([1.0, 0.2, 0.0]), None, DT, None)
    assert np.abs(limited * DT).max() == pytest.approx(0.005)


def test_secondary_is_cut_before_the_primary():
    limits = _limits(max_increment=1.0)
    primary = np.array([1.0, 0.0, 0.0])
    secondary = np.array([0.0, 4.0, 0.0])
    limited = limits.apply(np.zeros(3), primary, secondary, DT, None)
    np.testing.assert_allclose(limited, [1.0, 1.5, 0.0])


def test_cartesian_speed_is_capped():
    limits = _limits(max_increment=1.0)
    jacobian = np.eye(3)
    limited = limits.apply(np.zeros(3), np.array([0.3, 0.4, 0.0]), None, DT, jacobian)
    assert np.linalg.norm(jacobian @ limited) == pytest.approx(0.25)


def test_weighting_penalises_only_motion_toward_the_nearer_limit():
    weighting = JointLimitWeighting(np.array([-1.0]), np.array([1.0]))
    q = np.array([0.8])
    assert weighting.weights(q, np.array([0.1]))[0] > 5.0
    assert weighting.weights(q, np.array([-0.1]))[0] == 1.0
    assert weighting.weights(np.array([0.0]), np.array([0.1]))[0] == 1.0


def _row(distance, rate_per_unit):
    return ProximityRow(distance, np.array([rate_per_unit, 0.0]))


def test_repulsion_acts_only_inside_the_influence_distance():
    level = RepulsionLevel(influence=0.35, inner=0.18, gain=0.15)
    assert not level.compute_velocity([_row(0.36, 1.0)], 2).any()
    weak = level.compute_velocity([_row(0.30, 1.0)], 2)
    strong = level.compute_velocity([_row(0.20, 1.0)], 2)
    assert 0 < weak[0] < strong[0] <= 0.15


def test_distance_constraint_activates_only_when_broken():
    level = DistanceConstraintLevel(activation=0.18, push_speed=0.05)
    rows = [_row(0.15, 1.0), _row(0.25, 1.0)]
    j, rate = level.violated(rows, np.array([-1.0, 0.0]))  # approaching both
    assert j.shape == (1, 2) and rate[0] == pytest.approx(0.05 * 0.03 / 0.18)
    j, _ = level.violated(rows, np.array([1.0, 0.0]))  # receding
    assert j.shape[0] == 0


def test_monitor_scales_approach_to_zero_at_minimum_clearance():
    monitor = ClearanceMonitor(stop_distance=0.06, slow_distance=0.12, max_approach_speed=0.25)
    approaching = np.array([-0.25, 0.0])
    assert monitor.scale([_row(0.20, 1.0)], approaching) == 1.0
    assert monitor.scale([_row(0.09, 1.0)], approaching) == pytest.approx(0.5)
    assert monitor.scale([_row(0.06, 1.0)], approaching) == 0.0
    assert monitor.scale([_row(0.03, 1.0)], -approaching) == 1.0  # backing off is free


def test_collision_distances_must_nest():
    with pytest.raises(ControlError, match="nest"):
        CameraControlParameters(constraint_distance=0.4)
    with pytest.raises(ControlError, match="target point"):
        CameraControlParameters(target_point="elbow")  # type: ignore[arg-type]


def test_servo_cuts_fast_steps_and_clips_limits():
    servo = SimulatedServo(np.array([-1.0]), np.array([1.0]), np.array([2.0]), DT, np.array([0.0]))
    servo.command_positions(np.array([0.5]))
    assert servo.read_positions()[0] == pytest.approx(0.02)
    assert servo.limited_steps == 1
    servo.set_positions(np.array([0.995]))
    servo.command_positions(np.array([1.01]))
    assert servo.read_positions()[0] == 1.0


def test_servo_refuses_nan_and_wrong_shape_and_stays_put():
    servo = SimulatedServo(np.zeros(2) - 1, np.ones(2), np.ones(2), DT, np.zeros(2))
    for bad in (np.array([np.nan, 0.0]), np.array([0.0]), np.array([np.inf, 0.0])):
        with pytest.raises(ValueError):
            servo.command_positions(bad)
    np.testing.assert_array_equal(servo.read_positions(), [0.0, 0.0])
