"""The zoom distance controller F_d of the paper's equation (1).

    F_d = −k J_vᵀ (p − x_r)/‖p − x_r‖ · (y_desired − ‖p − x_r‖)

A joint velocity that moves the camera along the line of sight toward the commanded
distance; equation (2) imposes it in the null space of the pointing task.

Through the null-space projection P W⁻¹ of equation (2), F_d changes the distance at
ḋ = k g (y_desired − ‖p − x_r‖) with g = gᵀ P W⁻¹ g, g = J_vᵀ u (u the unit line of sight):
g varies by an order of magnitude over the workspace, and so would the zoom's speed. With
``normalised`` (the default) the solver picks k = k₀ / g, so the zoom error decays at the
rate k₀ in every pose. It is still equation (1) in the null space, with a pose-dependent k.
"""

from __future__ import annotations

import numpy as np

from app.control.pointing_task import LineOfSight


class ZoomTask:
    """Hold the camera at a commanded distance from the target along the line of sight."""

    def __init__(self, gain: float, normalised: bool = True) -> None:
        self.gain = gain  # k₀ [1/s] if normalised, else k of equation (1)
        self.normalised = normalised

    def compute_error(self, sight: LineOfSight, distance_command: float) -> float:
        """y_desired − ‖p − x_r‖ [m]: positive when the camera is too close."""
        return distance_command - sight.distance

    def compute_velocity(
        self, sight: LineOfSight, distance_command: float, camera_jacobian: np.ndarray
    ) -> np.ndarray:
        """F_d of equation (1), a joint velocity (n,)."""
        error = self.compute_error(sight, distance_command)
        return -self.gain * self.gradient(sight, camera_jacobian) * error

    @staticmethod
    def gradient(sight: LineOfSight, camera_jacobian: np.ndarray) -> np.ndarray:
        """J_vᵀ u: the joint direction of equation (1)."""
        return camera_jacobian[:3].T @ sight.u_world
