"""The minimal 2-D pointing task Σ(q) of the active camera control (paper section 2.3).

The line of sight to the target ``p`` in the camera frame is ``u = R_cᵀ (p − x_c) / d`` with
``d = ‖p − x_c‖``. Its stereographic projection (Bjerkeng, Pettersen, Kyrkjebø, IROS 2011)

    Σ = [u_x / (1 + u_z),  u_y / (1 + u_z)]ᵀ

is zero exactly when the optical axis (+z) points at ``p``, has ‖Σ‖ = tan(θ/2) for the
pointing error θ, and is singular only when ``p`` is straight behind the camera. With
``u_w = R_c u``, the line of sight moves as

    u̇ = R_cᵀ (I − u_w u_wᵀ)(ṗ − v) / d + [u]× R_cᵀ ω,

so the task Jacobian is ``J_t = ∂Σ/∂u (−R_cᵀ (I − u_w u_wᵀ) J_v / d + [u]× R_cᵀ J_ω)`` and a
moving target adds the feed-forward ``∂Σ/∂u R_cᵀ (I − u_w u_wᵀ) ṗ / d``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.kinematics.configuration import CellConfiguration, skew

# Below this, 1 + u_z is held: the target is within about 2.6° of straight behind the
# camera, where the projection is singular. The task still turns the camera from there.
_MIN_ONE_PLUS_UZ = 1e-3


@dataclass(frozen=True)
class LineOfSight:
    """The target seen from the camera: direction in the camera frame and distance."""

    u: np.ndarray  # unit line of sight in the camera frame
    u_world: np.ndarray  # the same in world axes
    distance: float  # [m]

    @property
    def pointing_error(self) -> float:
        """Angle between the optical axis and the line of sight [rad]."""
        return math.acos(max(-1.0, min(1.0, float(self.u[2]))))


class PointingTask:
    """Keep the camera frame's +z axis on a target point."""

    def __init__(self, camera_frame: int) -> None:
        self.camera_frame = camera_frame

    def line_of_sight(self, configuration: CellConfiguration, target: np.ndarray) -> LineOfSight:
        """Line of sight from the camera origin to ``target`` [m, world]."""
        pose = configuration.frame_pose(self.camera_frame)
        w = np.asarray(target, dtype=float) - pose.translation
        distance = float(np.linalg.norm(w))
        u_world = w / distance if distance > 1e-9 else pose.rotation[:, 2].copy()
        return LineOfSight(pose.rotation.T @ u_world, u_world, distance)

    @staticmethod
    def _projection_jacobian(u: np.ndarray) -> np.ndarray:
        s = max(1.0 + u[2], _MIN_ONE_PLUS_UZ)
        return np.array([[1.0, 0.0, -u[0] / s], [0.0, 1.0, -u[1] / s]]) / s

    def compute_error(self, sight: LineOfSight) -> np.ndarray:
        """Σ, the stereographic projection of the line of sight (2,)."""
        s = max(1.0 + sight.u[2], _MIN_ONE_PLUS_UZ)
        return np.array([sight.u[0] / s, sight.u[1] / s])

    def compute_jacobian(
        self, configuration: CellConfiguration, sight: LineOfSight, camera_jacobian: np.ndarray
    ) -> np.ndarray:
        """J_t = ∂Σ/∂q (2×n) from the camera's LOCAL_WORLD_ALIGNED Jacobian (6×n)."""
        rotation_t = configuration.frame_pose(self.camera_frame).rotation.T
        u_w = sight.u_world
        transverse = rotation_t @ (np.eye(3) - np.outer(u_w, u_w)) / max(sight.distance, 1e-6)
        du_dq = -transverse @ camera_jacobian[:3] + skew(sight.u) @ rotation_t @ camera_jacobian[3:]
        return self._projection_jacobian(sight.u) @ du_dq

    def feed_forward(
        self, configuration: CellConfiguration, sight: LineOfSight, target_velocity: np.ndarray
    ) -> np.ndarray:
        """Rate of Σ [1/s] that the target's own velocity [m/s, world] causes (2,)."""
        rotation_t = configuration.frame_pose(self.camera_frame).rotation.T
        u_w = sight.u_world
        du = rotation_t @ (target_velocity - u_w * (u_w @ target_velocity))
        return self._projection_jacobian(sight.u) @ du / max(sight.distance, 1e-6)
