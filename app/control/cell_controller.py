"""One control step of the whole cell: GR jog, then FR camera control, then the servos.

Per tick, in this order: read both robots' joints → kinematics once → near pairs and the
line of sight to the tool once → GR jog from the joystick axes (with its clearance
monitor) → FR camera control toward the GR target point, fed forward with the velocity
the jog just commanded (also in the line of sight's rate) → command both drivers. The
fixed-rate loop, input handling and learning live outside (the service and the
experiments call :meth:`CellController.step`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.control.camera_controller import CameraCommand, CameraController
from app.control.camera_parameters import CameraControlParameters
from app.control.gantry_jog import GantryJog, JogParameters
from app.control.proximity_points import proximity_rows
from app.control.robot_driver import RobotDriver
from app.control.sight_rows import sight_rows
from app.kinematics.cell_model import CellModel
from app.kinematics.configuration import CellConfiguration
from app.kinematics.distances import DistanceQuery
from app.kinematics.line_of_sight import LineOfSightQuery, SightContact, Visibility

ALL_GROUPS = ("fr-gr", "fr-structure", "gr-structure")
SIGHT_REPORT_DISTANCE = 0.15  # [m] the line-of-sight clearance is measured (and capped) up to this
# A driver whose robot lags its commands (``lags_commands``: a real one, its position loop
# and the RSI trajectory) is commanded from the last command, not from the measured
# position, or it would move at about v·(period / lag). Further behind than this time at
# full speed, the command starts again from the measured position (a robot that did not
# follow: blocked, clipped). Other drivers (the simulated servo reaches every command) are
# commanded from the measured position.
FOLLOWING_WINDOW_S = 0.1  # [s]


@dataclass(frozen=True)
class CellStep:
    """What one tick measured (before its motion) and commanded."""

    fr_q: np.ndarray  # [rad] measured at the start of the tick
    gr_q: np.ndarray  # gantry [m], arm [rad]
    camera_position: np.ndarray  # [m] world
    camera_direction: np.ndarray  # optical axis, unit, world
    camera_rotation: np.ndarray  # 3×3 world rotation of the FR's camera frame (z: the optical axis)
    target_position: np.ndarray  # [m] the point the camera follows
    tool_position: np.ndarray  # [m] GR tool point
    tool_velocity: np.ndarray  # [m/s] commanded this tick
    pointing_error_deg: float
    zoom_distance: float  # [m] measured camera-to-target distance
    fr_clearance: float  # [m] least FR distance to the GR and the structure (capped)
    gr_clearance: float  # [m] least GR distance to the structure and the FR (capped)
    fr_velocity: np.ndarray  # [rad/s] commanded
    gr_velocity: np.ndarray
    active_constraints: int  # level (b) constraints stacked this tick
    fr_monitor_scale: float  # level (c), 1 = no intervention
    gr_monitor_scale: float
    # Visibility of the tool point (app.kinematics.line_of_sight); the defaults stand when
    # it was not measured (CellController(measure_visibility=False), the zoom plant).
    los_measured: bool = False
    visible: bool = True  # in the camera's view with a clear line of sight
    los_in_view: bool = True  # in the camera's view, whatever is in between
    los_clearance_m: float = math.inf  # [m] line of sight to the nearest body (capped), ≤ 0 blocked
    los_blockers: tuple[str, ...] = ()  # bodies the line of sight touches, nearest first
    los_nearest: SightContact | None = None  # the nearest body: witness points and normal
    # The viewpoint offset (α, β) [rad] from the nominal view applied after this tick
    # (app.control.viewpoint_task); (0, 0) when none is.
    viewpoint_offset: tuple[float, float] = (0.0, 0.0)


def _visibility_fields(visibility: Visibility | None) -> dict:
    """CellStep's visibility fields (their defaults when the line of sight was not measured).

    Only the nearest body's contact is kept: a step is pickled to the service every tick.
    """
    if visibility is None:
        return {}
    return {
        "los_measured": True,
        "visible": visibility.visible,
        "los_in_view": visibility.in_view,
        "los_clearance_m": visibility.clearance,
        "los_blockers": visibility.blockers,
        "los_nearest": visibility.nearest,
    }


class CellController:
    """Both robots' controllers over one kinematic model, stepped at a fixed period."""

    def __init__(
        self,
        cell: CellModel,
        fr_driver: RobotDriver,
        gr_driver: RobotDriver,
        dt: float,
        camera_parameters: CameraControlParameters | None = None,
        jog_parameters: JogParameters | None = None,
        halt_time: float = 0.1,
        measure_visibility: bool = True,
    ) -> None:
        """``measure_visibility`` False skips the line of sight (and so occlusion
        avoidance): the step as it was before them, for benchmarks to compare."""
        self.cell = cell
        self.measure_visibility = measure_visibility
        self.fr_driver = fr_driver
        self.gr_driver = gr_driver
        self.dt = dt  # [s]
        self.halt_time = halt_time  # [s] a halt ramps each joint from full speed to 0 in this
        self._fr_velocity = np.zeros(cell.fr.dof)
        self._gr_velocity = np.zeros(cell.gr.dof)
        self._commanded: dict[str, np.ndarray | None] = {"fr": None, "gr": None}
        self.camera = CameraController(cell, camera_parameters)
        self.jog = GantryJog(cell, jog_parameters)
        self.distances = DistanceQuery(cell)
        self.sight = LineOfSightQuery(cell)
        self.configuration = CellConfiguration(cell)
        # Each pair group matters out to the farthest distance a level acts at.
        influence = self.camera.parameters.influence_distance
        gr_slow = self.jog.parameters.slow_distance
        self._cutoffs = {
            "fr-gr": max(influence, gr_slow),
            "fr-structure": influence,
            "gr-structure": gr_slow,
        }
        self._sight_cutoff = max(SIGHT_REPORT_DISTANCE, self.camera.parameters.sight_influence)
        self._excluded = self._inactive_tools()
        self.read_state()

    def _inactive_tools(self) -> frozenset[int]:
        return frozenset(i for n, i in self.cell.tool_geometry.items() if n != self.cell.tool_name)

    def select_tool(self, name: str) -> None:
        """Mount tool ``name`` on the GR (frame and collision body)."""
        self.cell.select_tool(name)
        self._excluded = self._inactive_tools()
        self.read_state()

    def read_state(self) -> CellConfiguration:
        """Read both drivers and update the kinematics."""
        q = np.concatenate([self.fr_driver.read_positions(), self.gr_driver.read_positions()])
        self.configuration.update(q)
        return self.configuration

    def step(
        self,
        gr_axes: np.ndarray,
        zoom_distance: float,
        *,
        move_gr: bool = True,
        move_fr: bool = True,
        configuration: CellConfiguration | None = None,
        viewpoint: tuple[float, float] | None = None,
    ) -> CellStep:
        """One tick: jog the GR by ``gr_axes`` (x, y, z, yaw[, pitch] in [−1, 1]), keep the
        camera on the target at ``zoom_distance`` [m].

        ``configuration`` is this tick's state if the caller already read it with
        :meth:`read_state` (Algorithm 1 reads the tool position first); None reads now.
        ``viewpoint`` is the camera's commanded offset (Δaz, Δel) [rad] from the nominal
        view around the target point (None: none, :mod:`app.control.viewpoint_task`).

        A robot not allowed to move halts smoothly: its joint velocities ramp down to zero
        within ``halt_time`` (a controlled stop, as MoveIt Servo halts), the ramp still
        subject to the position limits and the clearance monitor.
        """
        cell, dt = self.cell, self.dt
        if configuration is None:
            configuration = self.read_state()
        near = self.distances.near_pairs(configuration, ALL_GROUPS, self._cutoffs, self._excluded)
        fr_near = [p for p in near if p.group != "gr-structure"]
        gr_near_a = [p for p in near if p.group == "gr-structure"]
        gr_near_b = [p for p in near if p.group == "fr-gr"]
        gr_rows = proximity_rows(configuration, cell.gr, gr_near_a, True) + proximity_rows(
            configuration, cell.gr, gr_near_b, False
        )
        fr_rows = proximity_rows(configuration, cell.fr, fr_near, True)
        visibility = (
            self.sight.measure(configuration, self._sight_cutoff) if self.measure_visibility else None
        )

        gr_q = configuration.robot_q(cell.gr)
        fr_q = configuration.robot_q(cell.fr)
        if move_gr:
            jog = self.jog.command(configuration, gr_axes, gr_rows, dt)
            gr_velocity, gr_scale = jog.velocity, jog.monitor_scale
        else:
            self.jog.hold_orientation(configuration)
            gr_velocity = self._ramp_down(self._gr_velocity, cell.gr.velocity_limit)
            gr_velocity = self.jog.limits.clamp(gr_q, gr_velocity, dt)
            gr_scale = self.jog.monitor.scale(gr_rows, gr_velocity)
            gr_velocity = gr_velocity * gr_scale
        tool_jacobian = configuration.frame_jacobian(cell.tool_frame, cell.gr)
        tool_velocity = tool_jacobian[:3] @ gr_velocity
        target = configuration.frame_position(self.camera.target_frame)
        if move_fr:
            target_velocity = tool_velocity
            if self.camera.target_frame != cell.tool_frame:
                target_jacobian = configuration.frame_jacobian(self.camera.target_frame, cell.gr)
                target_velocity = target_jacobian[:3] @ gr_velocity
            near_sight = []
            if self.camera.tasks.sight is not None and visibility is not None:
                near_sight = sight_rows(
                    configuration,
                    cell,
                    visibility,
                    gr_velocity,
                    tool_velocity,
                    self.camera.parameters.sight_influence,
                )
            camera: CameraCommand = self.camera.command(
                configuration, zoom_distance, target_velocity, fr_rows, dt, near_sight, viewpoint
            )
            fr_velocity, sight = camera.velocity, camera.solution.sight
            active, fr_scale = camera.solution.active_constraints, camera.monitor_scale
        else:
            self.camera.reset()
            fr_velocity = self._ramp_down(self._fr_velocity, cell.fr.velocity_limit)
            fr_velocity = self.camera.limits.clamp(fr_q, fr_velocity, dt)
            fr_scale = self.camera.monitor.scale(fr_rows, fr_velocity)
            fr_velocity, active = fr_velocity * fr_scale, 0
            sight = self.camera.tasks.pointing.line_of_sight(configuration, target)

        pose = configuration.frame_pose(cell.camera_frame)
        report = CellStep(
            fr_q=fr_q,
            gr_q=gr_q,
            camera_position=np.array(pose.translation),
            camera_direction=np.array(pose.rotation[:, 2]),
            camera_rotation=np.array(pose.rotation),
            target_position=target,
            tool_position=configuration.frame_position(cell.tool_frame),
            tool_velocity=tool_velocity,
            pointing_error_deg=math.degrees(sight.pointing_error),
            zoom_distance=sight.distance,
            fr_clearance=min((p.distance for p in fr_near), default=self._cutoffs["fr-gr"]),
            gr_clearance=min((p.distance for p in gr_near_a + gr_near_b), default=self._cutoffs["fr-gr"]),
            fr_velocity=fr_velocity,
            gr_velocity=gr_velocity,
            active_constraints=active,
            fr_monitor_scale=fr_scale,
            gr_monitor_scale=gr_scale,
            viewpoint_offset=self.camera.viewpoint_offset,
            **_visibility_fields(visibility),
        )
        self._fr_velocity, self._gr_velocity = fr_velocity, gr_velocity
        self._command("fr", fr_q, fr_velocity, moving=move_fr)
        self._command("gr", gr_q, gr_velocity, moving=move_gr)
        return report

    def _command(self, robot: str, q: np.ndarray, velocity: np.ndarray, *, moving: bool) -> None:
        """Command ``base + velocity·dt`` (and ``velocity``) within the joint limits, from
        the last command as base while the robot follows it, else from the measured ``q``.

        A halted robot at rest holds instead, so that a real robot's correction stays
        constant while halted (its measured positions lag the command, and commanding them
        would creep back).
        """
        driver = self.fr_driver if robot == "fr" else self.gr_driver
        index = self.cell.fr if robot == "fr" else self.cell.gr
        if not moving and not velocity.any():
            self._commanded[robot] = None
            driver.hold()
            return
        base = self._commanded[robot] if getattr(driver, "lags_commands", False) else None
        if base is not None and np.any(np.abs(base - q) > index.velocity_limit * FOLLOWING_WINDOW_S):
            base = None
        target = (q if base is None else base) + velocity * self.dt
        if base is not None:
            target = np.clip(target, index.lower, index.upper)
        self._commanded[robot] = target
        driver.command_positions(target, velocity)

    def _ramp_down(self, velocity: np.ndarray, velocity_limit: np.ndarray) -> np.ndarray:
        step = velocity_limit * self.dt / self.halt_time
        return np.sign(velocity) * np.maximum(np.abs(velocity) - step, 0.0)
