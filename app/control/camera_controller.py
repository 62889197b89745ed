"""The FR camera controller: solve step, joint-limit weighting, limits and monitor (c)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.control.camera_parameters import CameraControlParameters
from app.control.camera_solver import CameraSolution, CameraTasks, solve_camera
from app.control.clearance_monitor import ClearanceMonitor
from app.control.distance_constraint import DistanceConstraintLevel
from app.control.errors import ControlError
from app.control.joint_limit_weighting import JointLimitWeighting
from app.control.pointing_task import PointingTask
from app.control.proximity_points import ProximityRow
from app.control.repulsion import RepulsionLevel
from app.control.sight_level import SightAvoidanceLevel
from app.control.sight_rows import SightRow
from app.control.velocity_limits import VelocityLimits
from app.control.viewpoint_task import SETTLED_OFFSET, ViewpointTask
from app.control.zoom_task import ZoomTask
from app.kinematics.cell_model import CellModel
from app.kinematics.configuration import CellConfiguration


@dataclass(frozen=True)
class CameraCommand:
    """What the camera controller commands for one tick, and why."""

    velocity: np.ndarray  # [rad/s] (6,), after limits and the monitor
    solution: CameraSolution
    monitor_scale: float  # level (c)'s factor, 1 when it did not intervene
    viewpoint_offset: tuple[float, float] = (0.0, 0.0)  # (α, β) [rad] applied after this tick

    @property
    def pointing_error(self) -> float:
        """Angle between optical axis and line of sight [rad] before this tick's motion."""
        return self.solution.sight.pointing_error

    @property
    def distance(self) -> float:
        """Camera-to-target distance [m] before this tick's motion."""
        return self.solution.sight.distance


class CameraController:
    """Keeps the FR camera on the target at the commanded zoom distance."""

    def __init__(self, cell: CellModel, parameters: CameraControlParameters | None = None):
        self.cell = cell
        self.parameters = p = parameters or CameraControlParameters()
        self.tasks = CameraTasks(
            pointing=PointingTask(cell.camera_frame),
            zoom=ZoomTask(p.zoom_gain, p.zoom_normalised),
            repulsion=RepulsionLevel(p.influence_distance, p.constraint_distance, p.repulsion_speed),
            constraint=DistanceConstraintLevel(p.constraint_distance, p.push_speed),
            pointing_gain=p.pointing_gain,
            damping_threshold=p.damping_threshold,
            max_damping=p.max_damping,
            sight=SightAvoidanceLevel(
                p.sight_margin,
                p.sight_activation,
                p.sight_influence,
                p.sight_repulsion_speed,
                p.sight_approach_speed,
            )
            if p.sight_avoidance
            else None,
            viewpoint=ViewpointTask(p.viewpoint_gain, p.viewpoint_speed),
        )
        robot = cell.fr
        self.weighting = JointLimitWeighting(robot.lower, robot.upper)
        self.limits = VelocityLimits(
            robot.lower,
            robot.upper,
            robot.velocity_limit,
            margin=p.joint_margin,
            cartesian_speed_cap=p.camera_speed_cap,
            max_increment=p.max_increment,
        )
        self.monitor = ClearanceMonitor(p.stop_distance, p.slow_distance, p.camera_speed_cap)
        self.target_frame = {"tool": cell.tool_frame, "wrist": cell.wrist_frame, "flange": cell.flange_frame}[
            p.target_point
        ]
        self._previous_velocity = np.zeros(robot.dof)
        self._viewpoint_offset = np.zeros(2)  # (α, β) [rad], see app.control.viewpoint_task

    @property
    def viewpoint_offset(self) -> tuple[float, float]:
        """The applied viewpoint offset (α, β) [rad] relative to the nominal view."""
        return float(self._viewpoint_offset[0]), float(self._viewpoint_offset[1])

    def reset(self) -> None:
        """Forget the previous command (used by the joint-limit weighting). The applied
        viewpoint offset stays: a halted camera has not moved back."""
        self._previous_velocity[:] = 0.0

    def _viewpoint_error(self, viewpoint: tuple[float, float] | None) -> np.ndarray | None:
        """(Δaz − α, Δel − β) [rad], or None when the task is not to be added."""
        commanded = (0.0, 0.0) if viewpoint is None else viewpoint
        if len(commanded) != 2 or not all(math.isfinite(v) for v in commanded):
            raise ControlError(f"the viewpoint must be two finite angles [rad], got {viewpoint!r}")
        offset = self._viewpoint_offset
        if commanded[0] == 0.0 and commanded[1] == 0.0:
            if not offset.any():
                return None
            if float(np.abs(offset).max()) < SETTLED_OFFSET:
                offset[:] = 0.0
                return None
        return np.array(commanded, dtype=float) - offset

    def command(
        self,
        configuration: CellConfiguration,
        distance_command: float,
        target_velocity: np.ndarray | None,
        rows: list[ProximityRow],
        dt: float,
        sight_rows: list[SightRow] | tuple[()] = (),
        viewpoint: tuple[float, float] | None = None,
    ) -> CameraCommand:
        """The FR joint velocity for this tick [rad/s]; ``dt`` is the control period [s].

        ``sight_rows`` are the bodies near the line of sight to the tool point (unused when
        occlusion avoidance is off). ``viewpoint`` is the commanded offset (Δaz, Δel) [rad]
        from the nominal view (None: (0, 0)); while it and the applied offset are 0 the
        viewpoint task is not added (:mod:`app.control.viewpoint_task`)."""
        robot = self.cell.fr
        q = configuration.robot_q(robot)
        jacobian = configuration.frame_jacobian(self.cell.camera_frame, robot)
        target = configuration.frame_position(self.target_frame)
        if not self.parameters.target_feed_forward:
            target_velocity = None
        view_error = self._viewpoint_error(viewpoint)

        def solve(w_inv: np.ndarray) -> tuple[np.ndarray, np.ndarray, CameraSolution]:
            solution = solve_camera(
                configuration,
                self.tasks,
                jacobian,
                target,
                target_velocity,
                distance_command,
                rows,
                w_inv,
                sight_rows,
                view_error,
            )
            return solution.primary, solution.secondary, solution

        w_inv = 1.0 / self.weighting.weights(q, self._previous_velocity)
        limited, solution = self.limits.saturated_solve(q, dt, jacobian[:3], w_inv, solve)
        scale = self.monitor.scale(rows, limited)
        velocity = limited * scale
        self._previous_velocity = velocity
        if solution.viewpoint_rates is not None:
            self._viewpoint_offset += (
                dt * _secondary_share(solution, limited, scale) * solution.viewpoint_rates
            )
        return CameraCommand(velocity, solution, scale, self.viewpoint_offset)


def _secondary_share(solution: CameraSolution, limited: np.ndarray, scale: float) -> float:
    """The share in [0, 1] of the null-space command that reached the joints: the speed
    limits' cut (the component of ``limited − primary`` along the secondary) times the
    monitor's ``scale``."""
    secondary = solution.secondary
    size = float(secondary @ secondary)
    if size <= 0.0:
        return 0.0
    share = float((limited - solution.primary) @ secondary) / size
    return min(max(share, 0.0), 1.0) * scale
