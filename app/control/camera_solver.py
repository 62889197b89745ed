"""The solve step of the active camera control: equation (2) with collision levels (a), (b)
and occlusion avoidance.

Without an active distance constraint this is the paper's equation (2),

    q̇ = J_w⁺ (−k_p Σ − Σ̇_ff) + (I − J_w⁺ J_t) W⁻¹ (F_d + F_rep),

with the target feed-forward Σ̇_ff and level (a)'s repulsion F_rep added to F_d. When
level (b) finds constraints that this solution breaks, they are stacked above pointing
(task priority, Siciliano & Slotine 1991):

    q̇₁ = J_d,w⁺ ḋ_min,   N₁ = I − J_d,w⁺ J_d,
    q̇₂ = q̇₁ + (J_t N₁)_w⁺ (σ̇* − J_t q̇₁),   N₂ = N₁ − (J_t N₁)_w⁺ (J_t N₁),
    q̇  = q̇₂ + N₂ W⁻¹ (F_d + F_rep).

Occlusion avoidance (:mod:`app.control.sight_level`) adds its repulsion to F_rep, and when
the solution so far breaks a line-of-sight inequality J_s q̇ ≥ ṡ*, stacks it under
pointing (and under level (b) if that is active), above the zoom:

    q̇₃ = q̇₂ + (J_s N₂)_w⁺ (ṡ* − J_s q̇₂),   N₃ = N₂ − (J_s N₂)_w⁺ (J_s N₂),
    q̇  = q̇₃ + N₃ W⁻¹ (F_d + F_rep).

Its part stays in the primary command, so the speed limits cut the zoom first.

The viewpoint task (:mod:`app.control.viewpoint_task`), when the controller gives it an
offset error, adds its F_v to F_d + F_rep: the lowest priority, under every level above.
Without it (``viewpoint_error`` None) nothing of it is computed.

The function is pure: same inputs, same output, nothing stored.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from app.control.distance_constraint import DistanceConstraintLevel
from app.control.pointing_task import LineOfSight, PointingTask
from app.control.proximity_points import ProximityRow
from app.control.repulsion import RepulsionLevel
from app.control.sight_level import SightAvoidanceLevel
from app.control.sight_rows import SightRow
from app.control.viewpoint_task import ViewpointTask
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
    sight: SightAvoidanceLevel | None = None  # occlusion avoidance, None when switched off
    viewpoint: ViewpointTask | None = None  # the operator's viewpoint, lowest priority


@dataclass(frozen=True)
class CameraSolution:
    """The joint velocity asked for and what it was computed from."""

    primary: np.ndarray  # [rad/s] (6,): pointing (and level (b) constraints)
    secondary: np.ndarray  # [rad/s] (6,): the null-space part, zoom and repulsion
    sight: LineOfSight
    active_constraints: int
    active_sight_constraints: int = 0  # line-of-sight inequalities stacked this tick
    viewpoint_rates: np.ndarray | None = None  # (dα/dt, dβ/dt) [rad/s] asked, None: no task


def solve_camera(
    configuration: CellConfiguration,
    tasks: CameraTasks,
    camera_jacobian: np.ndarray,
    target: np.ndarray,
    target_velocity: np.ndarray | None,
    distance_command: float,
    rows: list[ProximityRow],
    w_inv: np.ndarray,
    sight_rows: list[SightRow] | tuple[()] = (),
    viewpoint_error: np.ndarray | None = None,
) -> CameraSolution:
    """One camera control step: the FR joint velocity for this tick.

    ``w_inv`` is the diagonal of W⁻¹; a zero takes that joint out of the solve.
    ``sight_rows`` are the line of sight's near bodies (used when ``tasks.sight`` is set).
    ``viewpoint_error`` (Δaz − α, Δel − β) [rad] adds the viewpoint task (None: not added).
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
    rates = None
    if viewpoint_error is not None and tasks.viewpoint is not None:
        demand = tasks.viewpoint.demand(sight, camera_jacobian, viewpoint_error, project, w_inv)
        secondary, rates = secondary + demand.velocity, demand.rates
    near_sight = list(sight_rows)
    avoid = tasks.sight is not None and len(near_sight) > 0
    if tasks.sight is not None and avoid:
        secondary = secondary + tasks.sight.compute_velocity(near_sight, dof)
    primary = pinv @ sigma_rate
    null_space = project(w_inv * secondary)

    j_d, rate_d = tasks.constraint.violated(rows, primary + null_space)
    if j_d.shape[0] == 0:
        if not avoid:
            return _with_rates(CameraSolution(primary, null_space, sight, 0), rates)
        null_t = np.eye(dof) - pinv @ j_t
        clear = _clear_sight(tasks, near_sight, primary, null_t, w_inv, secondary, sight, 0)
        # Level (b) keeps its priority: if clearing the sight now breaks a distance
        # constraint, stack that constraint on top and clear the sight under both.
        j_d, rate_d = tasks.constraint.violated(rows, clear.primary + clear.secondary)
        if j_d.shape[0] == 0:
            return _with_rates(clear, rates)
    pinv_d = damped_weighted_pinv(j_d, w_inv, tasks.damping_threshold, tasks.max_damping)
    first = pinv_d @ rate_d
    null_d = np.eye(dof) - pinv_d @ j_d
    j_t_projected = j_t @ null_d
    pinv_t = damped_weighted_pinv(j_t_projected, w_inv, tasks.damping_threshold, tasks.max_damping)
    second = first + pinv_t @ (sigma_rate - j_t @ first)
    null_dt = null_d - pinv_t @ j_t_projected
    if avoid:
        return _with_rates(
            _clear_sight(tasks, near_sight, second, null_dt, w_inv, secondary, sight, j_d.shape[0]), rates
        )
    solution = CameraSolution(second, null_dt @ (w_inv * secondary), sight, j_d.shape[0])
    return _with_rates(solution, rates)


def _clear_sight(
    tasks: CameraTasks,
    sight_rows: list[SightRow],
    primary: np.ndarray,
    null: np.ndarray,
    w_inv: np.ndarray,
    secondary: np.ndarray,
    sight: LineOfSight,
    active: int,
) -> CameraSolution:
    """Stack the broken line-of-sight inequalities in the null space ``null`` of the
    tasks above them (primary solves those), with the zoom and repulsion below."""
    null_space = null @ (w_inv * secondary)
    assert tasks.sight is not None  # called only when the sight level is on
    j_s, rate_s = tasks.sight.violated(sight_rows, primary + null_space)
    if j_s.shape[0] == 0:
        return CameraSolution(primary, null_space, sight, active)
    j_s_projected = j_s @ null
    pinv_s = damped_weighted_pinv(j_s_projected, w_inv, tasks.damping_threshold, tasks.max_damping)
    third = primary + pinv_s @ (rate_s - j_s @ primary)
    null_s = null - pinv_s @ j_s_projected
    return CameraSolution(third, null_s @ (w_inv * secondary), sight, active, j_s.shape[0])


def _with_rates(solution: CameraSolution, rates: np.ndarray | None) -> CameraSolution:
    """``solution`` with the viewpoint rates asked this tick (itself when there are none)."""
    return solution if rates is None else replace(solution, viewpoint_rates=rates)
