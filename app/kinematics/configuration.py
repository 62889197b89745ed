"""The cell's configuration: joint positions plus the kinematics computed from them once.

As in pink and mink, a configuration wraps the model, its data and a read-only ``q``;
:meth:`CellConfiguration.update` runs forward kinematics, joint Jacobians and geometry
placements once per tick, and tasks, limits and distance queries read from it.
Jacobians are LOCAL_WORLD_ALIGNED: linear part = velocity of the frame origin in world
axes, angular part = angular velocity in world axes.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from app.kinematics.cell_model import CellModel, RobotIndex
from app.kinematics.errors import KinematicsError

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def skew(v: np.ndarray) -> np.ndarray:
    """The cross-product matrix [v]× with [v]× w = v × w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class CellConfiguration:
    """Joint positions of both robots and the kinematic quantities derived from them."""

    def __init__(self, cell: CellModel, q: np.ndarray | None = None) -> None:
        self.cell = cell
        self.model = cell.model
        self.data = cell.model.createData()
        self.geometry_data = pin.GeometryData(cell.geometry)
        self._q = np.zeros(cell.model.nq)
        # support[j, v] = 1 where velocity v moves joint j (v is one of j's ancestors or j).
        self._support = np.zeros((cell.model.njoints, cell.model.nv))
        for joint in range(1, cell.model.njoints):
            for ancestor in list(cell.model.supports[joint])[1:]:
                model_joint = cell.model.joints[ancestor]
                self._support[joint, model_joint.idx_v : model_joint.idx_v + model_joint.nv] = 1.0
        self._world_jacobian = np.zeros((6, cell.model.nv))  # data.J: WORLD, at the world origin
        self.update(cell.neutral() if q is None else q)

    @property
    def q(self) -> np.ndarray:
        """Joint positions of the cell (read-only view): FR then GR."""
        view = self._q.view()
        view.flags.writeable = False
        return view

    def robot_q(self, robot: RobotIndex) -> np.ndarray:
        """A copy of one robot's joint positions."""
        return self._q[robot.q_slice].copy()

    def update(self, q: np.ndarray) -> None:
        """Set ``q`` and recompute frames, joint Jacobians and geometry placements."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.model.nq,):
            raise KinematicsError(f"q must have shape ({self.model.nq},), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise KinematicsError("q must be finite")
        self._q[:] = q
        pin.computeJointJacobians(self.model, self.data, self._q)  # also forward kinematics
        self._world_jacobian[:] = self.data.J
        for frame in self.cell.tracked_frames:
            pin.updateFramePlacement(self.model, self.data, frame)
        pin.updateGeometryPlacements(self.model, self.data, self.cell.geometry, self.geometry_data)

    def frame_pose(self, frame_id: int) -> pin.SE3:
        """World pose of a frame updated in :meth:`update` (``CellModel.tracked_frames``)."""
        return self.data.oMf[frame_id]

    def frame_position(self, frame_id: int) -> np.ndarray:
        """World position of a frame [m] (a copy)."""
        return np.array(self.data.oMf[frame_id].translation)

    def frame_jacobian(self, frame_id: int, robot: RobotIndex) -> np.ndarray:
        """6×dof LOCAL_WORLD_ALIGNED Jacobian of a frame over one robot's joints."""
        full = pin.getFrameJacobian(self.model, self.data, frame_id, _LWA)
        return full[:, robot.q_slice]

    def distance_rows(
        self, joints: np.ndarray, points: np.ndarray, normals: np.ndarray, robot: RobotIndex
    ) -> np.ndarray:
        """(K, dof) rows nₖᵀ Jₖ: how one robot's joint velocity moves each of K world points
        ``points`` [m] (K, 3), carried rigidly by ``joints`` (K,), along ``normals`` (K, 3).

        One product for every point, from the joint Jacobians of :meth:`update` (pinocchio's
        ``data.J``, WORLD: the velocity of x is v₀ + ω × x, so nᵀJ(x) = nᵀJᵥ + (x × n)ᵀJ_ω),
        each masked to the joints that carry its point. The same as ``normals[k] @
        point_jacobian(joints[k], points[k], robot)`` for every k, in one call.
        """
        world = self._world_jacobian
        x, n = points, normals
        lever = np.empty_like(n)  # x × n, written out: np.cross costs 5× more on (K, 3)
        lever[:, 0] = x[:, 1] * n[:, 2] - x[:, 2] * n[:, 1]
        lever[:, 1] = x[:, 2] * n[:, 0] - x[:, 0] * n[:, 2]
        lever[:, 2] = x[:, 0] * n[:, 1] - x[:, 1] * n[:, 0]
        rows = n @ world[:3] + lever @ world[3:]
        rows *= self._support[joints]
        return rows[:, robot.q_slice]

    def point_jacobian(self, joint_id: int, point: np.ndarray, robot: RobotIndex) -> np.ndarray:
        """3×dof Jacobian of the velocity of world ``point`` [m] rigidly carried by ``joint_id``."""
        full = pin.getJointJacobian(self.model, self.data, joint_id, _LWA)[:, robot.q_slice]
        lever = point - self.data.oMi[joint_id].translation
        return full[:3] - skew(lever) @ full[3:]
