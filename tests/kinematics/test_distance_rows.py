"""All proximity rows in one product equal the per-point Jacobians they replace."""

from __future__ import annotations

import numpy as np

from app.kinematics import CellModel, load_cell_description
from app.kinematics.configuration import CellConfiguration


def test_distance_rows_equal_the_normal_times_each_point_jacobian() -> None:
    cell = CellModel(load_cell_description())
    rng = np.random.default_rng(7)
    q = cell.neutral() + rng.uniform(-0.3, 0.3, cell.model.nq)
    configuration = CellConfiguration(cell, q)
    for robot in (cell.fr, cell.gr):
        joints = np.array([0, *range(1, cell.model.njoints)] * 2)  # the world's, and every joint
        points = rng.uniform(-2.0, 2.0, (len(joints), 3))
        normals = rng.normal(size=(len(joints), 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        rows = configuration.distance_rows(joints, points, normals, robot)
        assert rows.shape == (len(joints), robot.dof)
        for k, joint in enumerate(joints):
            if joint == 0:  # a body on the world: no joint moves it
                assert not rows[k].any()
                continue
            expected = normals[k] @ configuration.point_jacobian(int(joint), points[k], robot)
            assert np.allclose(rows[k], expected, atol=1e-12), (robot.name, joint)
        # Points carried by the other robot's joints do not move with this robot's: their
        # rows are zero, the others' not.
        assert (np.abs(rows).sum(axis=1) == 0).any() and (np.abs(rows).sum(axis=1) > 0).any()
