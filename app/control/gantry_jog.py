"""GR teleoperation: a Cartesian jog of the tool from normalised joystick axes.

The axes (x, y, z, yaw, pitch) in [−1, 1] ask for the tool point's linear velocity
``v = max_speed · (x, y, z)`` (its norm capped at ``max_speed``), a yaw rate about the
world z axis and a pitch rate that tilts the tool's axis a up (positive) or down, about
the horizontal axis a × z (the tool frame's y axis when the tool points straight up or
down), so that the laser can be aimed; the tool's orientation is otherwise held, with a
proportional correction of any drift. Four axes (x, y, z, yaw) still work: no pitch.
The 6-D task is resolved over gantry and arm (9 joints) by weighted damped least
squares; the arm is dearer to move than the gantry, and the null space pulls the arm
toward its home posture, so long moves go to the gantry and the wrist stays well
conditioned. The command then passes the same joint limits as the FR and a clearance
monitor against the structure and the FR.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from app.control.clearance_monitor import ClearanceMonitor
from app.control.proximity_points import ProximityRow
from app.control.velocity_limits import VelocityLimits
from app.control.weighted_pseudoinverse import damped_weighted_pinv
from app.kinematics.cell_model import CellModel
from app.kinematics.configuration import CellConfiguration


@dataclass(frozen=True)
class JogParameters:
    """Speeds, weights and clearances of the GR jog."""

    max_speed: float = 0.25  # [m/s] tool point at full deflection (ISO 10218-1 reduced speed)
    max_yaw_rate: float = 0.5  # [rad/s] at full yaw deflection
    max_pitch_rate: float = 0.5  # [rad/s] at full pitch deflection
    orientation_gain: float = 2.0  # [1/s] correction of orientation drift
    posture_gain: float = 1.0  # [1/s] pull of the arm toward home, in the null space
    arm_weight: float = 4.0  # arm joints cost this much more than gantry axes
    stop_distance: float = 0.06  # [m] minimum clearance to the structure and the FR (as the FR)
    slow_distance: float = 0.15  # [m] the monitor starts slowing the approach here
    joint_margin: float = 0.1  # [rad] or [m] short of each URDF limit
    max_increment: float = 0.02  # [rad] or [m] per tick


@dataclass(frozen=True)
class JogCommand:
    """The GR joint velocity for this tick and the tool velocity it gives."""

    velocity: np.ndarray  # (9,) [m/s] gantry, [rad/s] arm
    tool_velocity: np.ndarray  # [m/s] world, after limits and monitor
    monitor_scale: float


def pitch_axis(tool_rotation: np.ndarray) -> np.ndarray:
    """The unit world axis a positive pitch turns the tool about: a × z, tilting its axis a
    (the frame's z column) up; the frame's own y axis when a is vertical."""
    axis = np.cross(tool_rotation[:, 2], np.array([0.0, 0.0, 1.0]))
    size = float(np.linalg.norm(axis))
    return axis / size if size > 1e-6 else tool_rotation[:, 1].copy()


class GantryJog:
    """Resolve joystick axes into GR joint velocities."""

    def __init__(self, cell: CellModel, parameters: JogParameters | None = None) -> None:
        self.cell = cell
        self.parameters = p = parameters or JogParameters()
        robot = cell.gr
        self.limits = VelocityLimits(
            robot.lower,
            robot.upper,
            robot.velocity_limit,
            margin=p.joint_margin,
            cartesian_speed_cap=p.max_speed,
            max_increment=p.max_increment,
        )
        self.monitor = ClearanceMonitor(p.stop_distance, p.slow_distance, p.max_speed)
        self.weights = np.array([1.0] * 3 + [p.arm_weight] * 6)
        self.home = np.asarray(cell.description.gr_home, dtype=float)
        self._reference: np.ndarray | None = None  # held tool orientation (world)

    def hold_orientation(self, configuration: CellConfiguration) -> None:
        """Take the tool's current orientation as the one to hold."""
        self._reference = configuration.frame_pose(self.cell.tool_frame).rotation.copy()

    def command(
        self,
        configuration: CellConfiguration,
        axes: np.ndarray,
        rows: list[ProximityRow],
        dt: float,
    ) -> JogCommand:
        """GR joint velocity for axes (x, y, z, yaw[, pitch]) in [−1, 1]; ``dt`` [s]."""
        p = self.parameters
        robot = self.cell.gr
        if self._reference is None:
            self.hold_orientation(configuration)
        linear = p.max_speed * np.asarray(axes[:3], dtype=float)
        norm = float(np.linalg.norm(linear))
        if norm > p.max_speed:
            linear *= p.max_speed / norm
        yaw_rate = p.max_yaw_rate * float(axes[3])
        pitch_rate = p.max_pitch_rate * float(axes[4]) if len(axes) > 4 else 0.0
        reference = self._reference
        assert reference is not None  # held above when there was none
        turn = np.array([0.0, 0.0, yaw_rate])  # [rad/s] world
        if pitch_rate != 0.0:
            turn = turn + pitch_rate * pitch_axis(reference)
        if yaw_rate != 0.0 or pitch_rate != 0.0:
            reference = pin.exp3(turn * dt) @ reference
            self._reference = reference
        rotation = configuration.frame_pose(self.cell.tool_frame).rotation
        drift = pin.log3(reference @ rotation.T)  # world-frame rotation still to make
        angular = turn + p.orientation_gain * drift
        twist = np.concatenate([linear, angular])

        jacobian = configuration.frame_jacobian(self.cell.tool_frame, robot)
        q = configuration.robot_q(robot)
        posture = np.zeros(robot.dof)
        posture[3:] = p.posture_gain * (self.home[3:] - q[3:])

        def solve(w_inv: np.ndarray) -> tuple[np.ndarray, np.ndarray, None]:
            pinv = damped_weighted_pinv(jacobian, w_inv, threshold=0.05, max_damping=0.05)
            weighted = w_inv * posture
            return pinv @ twist, weighted - pinv @ (jacobian @ weighted), None

        limited, _ = self.limits.saturated_solve(q, dt, jacobian[:3], 1.0 / self.weights, solve)
        scale = self.monitor.scale(rows, limited)
        velocity = limited * scale
        return JogCommand(velocity, jacobian[:3] @ velocity, scale)
