"""The learning camera platform controller: the paper's Algorithm 1 over the cell.

Per tick::

    p = GetRobotState()                        # the GR target point (tool by default)
    zoomDist = policy.Calc(p)                  # nominal + learned offset, eqs. (3)-(4)
    j = GetJoystick()
    desiredDist = zoomDist + j·maxChange
    err = desiredDist − zoomDist
    if |err| > errThreshold: policy.Train(p, err)
    CameraCtrl(p, zoomDist)                    # section 2.3

``zoomDist`` and ``desiredDist`` are held within the zoom limits, so the memory is never
taught a distance the camera may not take. The GR jogs from the other joystick axes.

The viewpoint (the paper's future work, section 6.1): the same lines for each of the two
viewpoint angles, the azimuth and the elevation offsets [rad] of the camera's direction
around the target point from the nominal view (:mod:`app.control.viewpoint_task`), with
their own joystick axes and networks (:class:`~app.learning.preference_networks.PreferenceNetworks`)::

    viewAngle = clamp(policy_angle.Calc(p))           # every control tick
    desiredAngle = clamp(viewAngle + j_angle·maxChange_angle)
    err = desiredAngle − viewAngle                     # every policy tick
    if |err| > errThreshold_angle: policy_angle.Train(p, err)
    CameraCtrl(p, zoomDist, viewAngles)

One policy tick that trains the zoom and an angle is one training of the memory (one
revision). With an empty memory and no viewpoint input both angles are exactly 0 and the
camera controller does not add the viewpoint task: the camera moves exactly as before.

Two rates. The camera control and ``policy.Calc`` run every control tick (100–250 Hz),
so the zoom follows the memory as the tool moves. The correction branch (lines 4–9)
runs every ``train_every``-th tick, the *policy tick* (10 Hz by default). The reason is
Table 1: a unit is added only for |err| > e_min = 8 mm, and err = j·maxChange, so
maxChange must exceed 8 mm per training step; at 100 Hz that would let the learned zoom
run at 0.8 m/s and more, far ahead of a camera capped at 0.25 m/s, and the operator
would overshoot. At 10 Hz, maxChange = 20 mm is a 0.2 m/s correction the camera can
follow. The paper ran Algorithm 1 as one Matlab loop; we keep its arithmetic per policy
tick exactly.

This class is clock-free: the service's loop steps it in real time, the experiments in
simulated time, with the same code.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.control.cell_controller import CellController, CellStep
from app.learning import PreferenceMemory
from app.loop.joystick import JoystickInput


@dataclass(frozen=True)
class ZoomParameters:
    """Algorithm 1's parameters, lengths in metres."""

    nominal: float = 1.0  # zoom distance of an empty memory
    minimum: float = 0.4  # shortest commanded zoom
    maximum: float = 1.8  # longest commanded zoom
    max_change: float = 0.02  # maxChange: desiredDist − zoomDist at full deflection [m]
    err_threshold: float = 0.002  # errThreshold [m]: |j| ≤ 0.1 is not learned (a dead band)
    train_every: int = 10  # control ticks per policy tick

    def __post_init__(self) -> None:
        if not 0.0 < self.minimum <= self.nominal <= self.maximum:
            raise ValueError("zoom limits must satisfy 0 < minimum <= nominal <= maximum")
        if not self.max_change > 0.0 or self.err_threshold < 0.0:
            raise ValueError("max_change must be > 0 and err_threshold >= 0")
        if self.train_every < 1:
            raise ValueError("train_every must be >= 1")


@dataclass(frozen=True)
class ViewpointParameters:
    """Algorithm 1's parameters for the viewpoint angles [rad], the zoom's counterparts.

    - ``max_azimuth`` 60° and ``max_elevation`` 30°: the commanded offsets from the nominal
      view are held within ±these. Measured in the cell with the tool at rest at its start
      point (the nominal view 24° above the tool): a commanded (57°, 29°) turns the camera
      by (38°, 17°) before level (a)'s repulsion holds it 0.22 m from the GR, so a wider
      range would only let the memory ask for what the collision levels refuse; ±30° of
      elevation keeps the camera between about −6° and 54° above the tool, neither below
      the work nor looking down past its own wrist.
    - ``max_change`` 0.02 rad per policy tick, 0.2 rad/s (11.5°/s) at the 10 Hz policy rate:
      at the 1 m nominal zoom a camera speed of 0.2 m/s, the zoom's own 0.2 m/s, that the
      0.25 m/s camera can follow. Above Table 1's e_min = 0.008 (read in radians), as the
      zoom's 20 mm is above its 8 mm, so a full-deflection correction grows a unit.
    - ``err_threshold`` 0.002 rad: a tenth of ``max_change``, the zoom's dead band |j| ≤ 0.1.
    """

    max_azimuth: float = math.radians(60.0)
    max_elevation: float = math.radians(30.0)
    max_change: float = 0.02  # [rad] desiredAngle − viewAngle at full deflection
    err_threshold: float = 0.002  # [rad] |j| ≤ 0.1 is not learned (the zoom's dead band)

    def __post_init__(self) -> None:
        if not (0.0 < self.max_azimuth <= math.pi and 0.0 < self.max_elevation < math.pi / 2):
            raise ValueError("viewpoint limits must be within (0, π] azimuth, (0, π/2) elevation")
        if not self.max_change > 0.0 or self.err_threshold < 0.0:
            raise ValueError("max_change must be > 0 and err_threshold >= 0")

    def clamp(self, azimuth: float, elevation: float) -> tuple[float, float]:
        """The offsets [rad] held within the limits."""
        return (
            min(max(azimuth, -self.max_azimuth), self.max_azimuth),
            min(max(elevation, -self.max_elevation), self.max_elevation),
        )


@dataclass(frozen=True)
class TickReport:
    """What one tick of Algorithm 1 did."""

    cell: CellStep
    position: np.ndarray  # p [m], the learning input
    learned_offset: float  # policy.Calc(p) − nominal, before this tick's training [m]
    commanded: float  # zoomDist [m], what the camera controller was given
    desired: float  # desiredDist [m]
    trained: bool  # whether policy.Train ran this tick
    error: float  # err [m] (0 between policy ticks)
    policy_tick: bool  # whether this was a policy tick
    # The viewpoint [rad] (azimuth, elevation) offsets from the nominal view:
    view_learned: tuple[float, float] = (0.0, 0.0)  # policy.Calc(p) before training
    view_commanded: tuple[float, float] = (0.0, 0.0)  # what the camera controller was given
    view_desired: tuple[float, float] = (0.0, 0.0)
    view_error: tuple[float, float] = (0.0, 0.0)  # err of each angle (0 between policy ticks)
    view_trained: tuple[bool, bool] = (False, False)  # whether each angle was trained


class LearningCamera:
    """Algorithm 1: memory lookup, operator correction, training, camera control."""

    def __init__(
        self,
        controller: CellController,
        memory: PreferenceMemory,
        zoom: ZoomParameters | None = None,
        viewpoint: ViewpointParameters | None = None,
    ) -> None:
        self.controller = controller
        self.memory = memory
        self.zoom = zoom or ZoomParameters()
        self.viewpoint = viewpoint or ViewpointParameters()
        self.ticks = 0

    def tick(
        self,
        joystick: JoystickInput,
        operator: str,
        tool: str,
        *,
        move: bool = True,
        learn: bool = True,
    ) -> TickReport:
        """One control tick. ``move`` False halts both robots; ``learn`` False trains nothing."""
        zoom = self.zoom
        policy_tick = self.ticks % zoom.train_every == 0
        self.ticks += 1
        configuration = self.controller.read_state()
        p = configuration.frame_position(self.controller.camera.target_frame)
        offset = self.memory.calc(operator, tool, p)
        zoom_dist = min(max(zoom.nominal + offset, zoom.minimum), zoom.maximum)
        desired, error, trained = zoom_dist, 0.0, False
        if policy_tick:
            wanted = zoom_dist + joystick.zoom * zoom.max_change
            desired = min(max(wanted, zoom.minimum), zoom.maximum)
            error = desired - zoom_dist
            trained = learn and abs(error) > zoom.err_threshold
        view = self.viewpoint
        learned = self.memory.calc_viewpoint(operator, tool, p)
        commanded = view.clamp(*learned)
        view_desired, view_error, view_trained = commanded, (0.0, 0.0), (False, False)
        if policy_tick:
            view_desired = view.clamp(
                commanded[0] + joystick.view_azimuth * view.max_change,
                commanded[1] + joystick.view_elevation * view.max_change,
            )
            view_error = (view_desired[0] - commanded[0], view_desired[1] - commanded[1])
            view_trained = (
                learn and abs(view_error[0]) > view.err_threshold,
                learn and abs(view_error[1]) > view.err_threshold,
            )
        if trained or view_trained[0] or view_trained[1]:
            self.memory.train(
                operator,
                tool,
                p,
                error if trained else None,
                azimuth=view_error[0] if view_trained[0] else None,
                elevation=view_error[1] if view_trained[1] else None,
            )
        step = self.controller.step(
            np.asarray(joystick.gr_axes()),
            zoom_dist,
            move_gr=move,
            move_fr=move,
            configuration=configuration,
            viewpoint=None if commanded == (0.0, 0.0) else commanded,
        )
        return TickReport(
            step,
            p,
            offset,
            zoom_dist,
            desired,
            trained,
            error,
            policy_tick,
            learned,
            commanded,
            view_desired,
            view_error,
            view_trained,
        )
