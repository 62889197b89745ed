"""Every Jacobian the controllers use matches central finite differences (error ≤ 1e-5)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from app.control.joint_limit_weighting import JointLimitWeighting
from app.control.pointing_task import PointingTask
from app.control.proximity_points import proximity_rows
from app.kinematics import CellConfiguration, DistanceQuery

STEP = 1e-6
TOLERANCE = 1e-5


def _perturbed_poses(cell, count=8, seed=11):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = cell.neutral()
        q[cell.fr.q_slice] += rng.uniform(-0.4, 0.4, 6)
        q[cell.gr.q_slice] += rng.uniform(-0.2, 0.2, 9)
        yield q


def _numeric_jacobian(function, q, columns):
    """Central differences of ``function(q)`` over the joints ``columns``."""
    base = np.asarray(function(q))
    result = np.zeros((base.size, columns.stop - columns.start))
    for k, i in enumerate(range(columns.start, columns.stop)):
        plus, minus = q.copy(), q.copy()
        plus[i] += STEP
        minus[i] -= STEP
        result[:, k] = (np.asarray(function(plus)) - np.asarray(function(minus))).ravel() / (2 * STEP)
    return result


@pytest.mark.parametrize("frame", ["camera", "tool"])
def test_frame_jacobians_are_local_world_aligned(cell, frame):
    configuration = CellConfiguration(cell)
    probe = CellConfiguration(cell)
    frame_id = cell.frame_id(frame)
    robot = cell.fr if frame == "camera" else cell.gr
    for q in _perturbed_poses(cell):
        configuration.update(q)
        analytic = configuration.frame_jacobian(frame_id, robot)
        rotation0 = configuration.frame_pose(frame_id).rotation.copy()

        def pose(qq, rotation0=rotation0):
            probe.update(qq)
            placement = probe.frame_pose(frame_id)
            # Small world-frame rotation from the reference: log3(R R0ᵀ).
            return np.concatenate([placement.translation, pin.log3(placement.rotation @ rotation0.T)])

        numeric = _numeric_jacobian(pose, q, robot.q_slice)
        np.testing.assert_allclose(analytic, numeric, atol=TOLERANCE)


def test_pointing_task_jacobian(cell):
    configuration = CellConfiguration(cell)
    probe = CellConfiguration(cell)
    task = PointingTask(cell.camera_frame)
    rng = np.random.default_rng(5)
    for q in _perturbed_poses(cell):
        configuration.update(q)
        target = cell.description.sample_work_points(1, rng)[0]
        sight = task.line_of_sight(configuration, target)
        jacobian = configuration.frame_jacobian(cell.camera_frame, cell.fr)
        analytic = task.compute_jacobian(configuration, sight, jacobian)

        def sigma(qq, target=target):
            probe.update(qq)
            return task.compute_error(task.line_of_sight(probe, target))

        numeric = _numeric_jacobian(sigma, q, cell.fr.q_slice)
        np.testing.assert_allclose(analytic, numeric, atol=TOLERANCE)


def test_pointing_feed_forward_is_the_rate_the_target_causes(cell):
    configuration = CellConfiguration(cell)
    task = PointingTask(cell.camera_frame)
    rng = np.random.default_rng(8)
    for q in _perturbed_poses(cell):
        configuration.update(q)
        target = cell.description.sample_work_points(1, rng)[0]
        velocity = rng.normal(size=3)
        sight = task.line_of_sight(configuration, target)
        analytic = task.feed_forward(configuration, sight, velocity)
        plus = task.compute_error(task.line_of_sight(configuration, target + STEP * velocity))
        minus = task.compute_error(task.line_of_sight(configuration, target - STEP * velocity))
        np.testing.assert_allclose(analytic, (plus - minus) / (2 * STEP), atol=TOLERANCE)


def test_zoom_distance_gradient_is_minus_line_of_sight_through_jv(cell):
    """Equation (1) relies on ∂‖p − x_r‖/∂q = −u_wᵀ J_v."""
    configuration = CellConfiguration(cell)
    probe = CellConfiguration(cell)
    task = PointingTask(cell.camera_frame)
    target = np.array(cell.description.locations["B"].position)
    for q in _perturbed_poses(cell):
        configuration.update(q)
        sight = task.line_of_sight(configuration, target)
        jacobian = configuration.frame_jacobian(cell.camera_frame, cell.fr)
        analytic = -(sight.u_world @ jacobian[:3])

        def distance(qq):
            probe.update(qq)
            return [task.line_of_sight(probe, target).distance]

        numeric = _numeric_jacobian(distance, q, cell.fr.q_slice)
        np.testing.assert_allclose(analytic[None, :], numeric, atol=TOLERANCE)


def test_point_jacobian_of_a_point_carried_by_a_joint(cell):
    configuration = CellConfiguration(cell)
    probe = CellConfiguration(cell)
    joint = cell.model.getJointId("fr_a5")
    offset = np.array([0.1, -0.05, 0.2])  # in the joint frame
    for q in _perturbed_poses(cell):
        configuration.update(q)
        point = configuration.data.oMi[joint].act(offset)
        analytic = configuration.point_jacobian(joint, point, cell.fr)

        def position(qq):
            probe.update(qq)
            return probe.data.oMi[joint].act(offset)

        numeric = _numeric_jacobian(position, q, cell.fr.q_slice)
        np.testing.assert_allclose(analytic, numeric, atol=TOLERANCE)


def test_proximity_rows_give_the_distance_rate(cell):
    """Level (a), (b) and (c) use ḋ = nᵀ J_p q̇; check it on smooth pairs (a sphere)."""
    query = DistanceQuery(cell)
    configuration = CellConfiguration(cell)
    probe = CellConfiguration(cell)
    checked = 0
    for q in _perturbed_poses(cell, count=6):
        configuration.update(q)
        near = [
            p
            for p in query.near_pairs(configuration, ("fr-structure",), 3.0)
            if p.a == "fr_link_5_0" and p.b.startswith(("pipe", "column"))
        ]
        rows = proximity_rows(configuration, cell.fr, near, robot_is_a=True)
        for pair, row in zip(near, rows, strict=True):

            def distance(qq, pair=pair):
                probe.update(qq)
                found = query.near_pairs(probe, ("fr-structure",), 3.0)
                return [next(p.distance for p in found if (p.a, p.b) == (pair.a, pair.b))]

            numeric = _numeric_jacobian(distance, q, cell.fr.q_slice)
            np.testing.assert_allclose(row.row[None, :], numeric, atol=TOLERANCE)
            checked += 1
    assert checked >= 6


def test_joint_limit_gradient_is_the_derivative_of_h(cell):
    weighting = JointLimitWeighting(cell.fr.lower, cell.fr.upper)
    lower, upper = cell.fr.lower, cell.fr.upper

    def h(q):
        return [np.sum((upper - lower) ** 2 / (4 * (upper - q) * (q - lower)))]

    rng = np.random.default_rng(2)
    for _ in range(10):
        q = rng.uniform(lower + 0.2, upper - 0.2)
        numeric = _numeric_jacobian(h, q, slice(0, 6))
        np.testing.assert_allclose(weighting.gradient(q)[None, :], numeric, rtol=1e-5, atol=1e-5)
