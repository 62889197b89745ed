"""The solve step of the active camera control: equation (2) with collision levels (a), (b).

Without an active distance constraint this is the paper's equation (2),

    q̇ = J_w⁺ (−k_p Σ − Σ̇_ff) + (I − J_w⁺ J_t) W⁻¹ (F_d + F_rep),

with the target feed-forward Σ̇_ff and level (a)'s repulsion F_rep added to F_d. When
level (b) finds constraints that this solution breaks, they are stacked above pointing
(task priority, Siciliano & Slotine 1991):

    q̇₁ = J_d,w⁺ ḋ_min,   N₁ = I − J_d,w⁺ J_d,
    q̇₂ = q̇₁ + (J_t N₁)_w⁺ (σ̇* − J_t q̇₁),   N₂ = N₁ − (J_t N₁)_w⁺ (J_t N₁),
    q̇  = q̇₂ + N₂ W⁻¹ (F_d + F_rep).

The function is pure: same inputs, same output, nothing stored.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.control.distance_constraint import DistanceConstraintLevel
from app.control.pointing_task import LineOfSight, PointingTask
from app.control.proximity_points import ProximityRow
from app.control.repulsion import RepulsionLevel
from app.control.weighted_pseudoinverse import damped_weighted_pinv
from app.control.zoom_task import ZoomTask
from app.kinematics.configuration import CellConfiguration

# Floor of the zoom's projected rate g [m²]: below it the pose can hardly zoom at all and
# a larger gain would only spin joints.
_MIN_ZOOM_RATE = 0.02


@dataclass(frozen=True)
class CameraTasks:
    """The tasks and solver levels of the camera controller."""

    pointing: PointingTask
    zoom: ZoomTask
    repulsion: RepulsionLevel
    constraint: DistanceConstraintLevel
    pointing_gain: float  # [1/s]
    damping_threshold: float
    max_damping: float


@dataclass(frozen=True)
class CameraSolution:
    """The joint velocity asked for and what it was computed from."""

    primary: np.ndarray  # [rad/s] (6,): pointing (and level (b) constraints)
    secondary: np.ndarray  # [rad/s] (6,): the null-space part, zoom and repulsion
    sight: LineOfSight
    active_constraints: int


def solve_camera(
    configuration: CellConfiguration,
    tasks: CameraTasks,
    camera_jacobian: np.ndarray,
    target: np.ndarray,
    target_velocity: np.ndarray | None,
    distance_command: float,
    rows: list[ProximityRow],
    w_inv: np.ndarray,
) -> CameraSolution:
    """One camera control step: the FR joint velocity for this tick.

    ``w_inv`` is the diagonal of W⁻¹; a zero takes that joint out of the solve.
    """
    sight = tasks.pointing.line_of_sight(configuration, target)
    sigma = tasks.pointing.compute_error(sight)
    j_t = tasks.pointing.compute_jacobian(configuration, sight, camera_jacobian)
    sigma_rate = -tasks.pointing_gain * sigma
    if target_velocity is not None:
        sigma_rate = sigma_rate - tasks.pointing.feed_forward(configuration, sight, target_velocity)
    dof = camera_jacobian.shape[1]
    pinv = damped_weighted_pinv(j_t, w_inv, tasks.damping_threshold, tasks.max_damping)

    def project(v: np.ndarray) -> np.ndarray:  # (I − J_w⁺ J_t) v
        return v - pinv @ (j_t @ v)

    secondary = tasks.zoom.compute_velocity(sight, distance_command, camera_jacobian)
    if tasks.zoom.normalised:
        gradient = tasks.zoom.gradient(sight, camera_jacobian)
        rate_per_gain = float(gradient @ project(w_inv * gradient))  # g of ZoomTask
        secondary = secondary / max(rate_per_gain, _MIN_ZOOM_RATE)
    secondary = secondary + tasks.repulsion.compute_velocity(rows, dof)
    primary = pinv @ sigma_rate
    null_space = project(w_inv * secondary)

    j_d, rate_d = tasks.constraint.violated(rows, primary + null_space)
    if j_d.shape[0] == 0:
        return CameraSolution(primary, null_space, sight, 0)
    pinv_d = damped_weighted_pinv(j_d, w_inv, tasks.damping_threshold, tasks.max_damping)
    first = pinv_d @ rate_d
    null_d = np.eye(dof) - pinv_d @ j_d
    j_t_projected = j_t @ null_d
    pinv_t = damped_weighted_pinv(
        j_t_projected, w_inv, tasks.damping_threshold, tasks.max_damping
    )
    second = first + pinv_t @ (sigma_rate - j_t @ first)
    null_dt = null_d - pinv_t @ j_t_projected
    return CameraSolution(second, null_dt @ (w_inv * secondary), sight, j_d.shape[0])
