"""Parameters of the active camera control, with the reasons for their defaults."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from app.control.errors import ControlError

TargetPoint = Literal["tool", "wrist", "flange"]


@dataclass(frozen=True)
class CameraControlParameters:
    """Gains, collision-avoidance distances and limits of the FR camera controller.

    The three collision-avoidance distances nest: ``influence`` > ``constraint`` >
    ``slow`` > ``stop``. Distances are between the URDF collision primitives, which are
    already 1–3 cm larger than the real links.

    - ``influence_distance`` 0.35 m, level (a): the null-space repulsion starts here, far
      enough out that the redundancy has turned the arm away before any constraint bites,
      close enough that a camera working at the shortest zoom (0.4 m to the tool point) is
      barely pushed.
    - ``constraint_distance`` 0.18 m, level (b): inside it a pair's distance may not shrink,
      with priority over pointing; outside the monitor's zone so that the solver settles
      the conflict smoothly before the monitor has to brake.
    - ``slow_distance`` 0.12 m and ``stop_distance`` 0.06 m, level (c): the independent
      monitor ramps the allowed approach speed from the 0.25 m/s cap down to zero over these
      6 cm (a deceleration of about 0.5 m/s², well within a KR 16's), leaving 6 cm for
      calibration error of a real cell and one tick of servo lag (1 mm at 250 mm/s, 4 ms).

    Occlusion avoidance keeps the line of sight to the tool point (a 1 cm capsule, see
    :mod:`app.kinematics.line_of_sight`) clear of the GR and the structure, below pointing
    and above the zoom in priority (:mod:`app.control.sight_level`):

    - ``sight_margin`` 0.03 m, the clearance kept: the collision primitives are already
      1–3 cm larger than the links they stand for, so 3 cm on top leaves the real tool point
      a clear view of at least 4 cm. It covers one tick of the GR's fastest relative motion
      (its 0.5 rad/s yaw swings a body 0.4 m behind the tool point by 2 mm per 10 ms tick)
      and a hand-eye calibration error of the camera's pose of about 1 cm at 1 m (0.5°).
    - ``sight_activation`` 0.06 m: inside it the clearance's rate is bounded (a velocity
      damper), twice the margin so that the bound ramps from ``sight_approach_speed``
      (0.1 m/s) to zero over 3 cm, a deceleration the camera's 0.25 m/s cap allows.
    - ``sight_influence`` 0.15 m: the repulsion starts here. The tool point may be as close as
      0.22 m in front of its changer (the vibrometer), so a larger zone would push the
      camera whenever it looks along the tool; at the GR's 0.5 rad/s yaw a body this far
      out reaches the margin in about 0.5 s, time for the 0.25 m/s camera to move 0.12 m.
    - ``sight_repulsion_speed`` 0.2 m/s at the margin, a little under the camera's cap.
    - ``sight_avoidance`` False switches the level off (the experiments compare both).

    The viewpoint task (:mod:`app.control.viewpoint_task`), the lowest priority:

    - ``viewpoint_gain`` 3 /s: the applied offset follows the commanded one with a time
      constant of 0.33 s (a step settles within 5 % in 1 s), so at the operator's fastest
      correction (0.2 rad/s, ``ViewpointParameters``) the camera lags 0.07 rad (4°)
      behind, and stops within 0.07 rad once released. Slower than pointing (4 /s), which
      it must never disturb.
    - ``viewpoint_speed`` 0.2 m/s: the fastest tangential camera speed it asks for, under the
      0.25 m/s cap so that pointing and the zoom keep a share; a learned 60° turn at 1 m
      (1 m of arc) then takes about 5 s.
    """

    pointing_gain: float = 4.0  # k_p of equation (2) [1/s]
    zoom_gain: float = 6.0  # k₀ [1/s]: equation (1)'s k = k₀/g, zoom error decays at k₀ (ZoomTask)
    zoom_normalised: bool = True
    target_feed_forward: bool = True  # add the target's velocity to the pointing task
    target_point: TargetPoint = "tool"  # the paper points at the GR wrist; we default to the tool
    damping_threshold: float = 0.04  # σ_min of J_t W⁻¹ J_tᵀ below which damping starts
    max_damping: float = 0.05  # λ_max of the damped pseudoinverse
    influence_distance: float = 0.35  # [m] level (a)
    repulsion_speed: float = 0.15  # [m/s] escape speed asked for at constraint_distance
    constraint_distance: float = 0.18  # [m] level (b)
    push_speed: float = 0.05  # [m/s] level (b) push-back at zero distance
    slow_distance: float = 0.12  # [m] level (c) starts slowing
    stop_distance: float = 0.06  # [m] level (c) minimum clearance
    camera_speed_cap: float = 0.25  # [m/s] Cartesian speed of the camera (ISO 10218-1)
    max_increment: float = 0.02  # [rad] largest joint step per tick (paper, section 4)
    joint_margin: float = 0.1  # [rad] stop short of each URDF limit (as MoveIt Servo)
    sight_avoidance: bool = True  # keep the line of sight to the tool point clear
    sight_margin: float = 0.03  # [m] line-of-sight clearance kept
    sight_activation: float = 0.06  # [m] the clearance's rate is bounded inside this
    sight_influence: float = 0.15  # [m] the line-of-sight repulsion starts here
    sight_repulsion_speed: float = 0.2  # [m/s] escape speed asked for at the margin
    sight_approach_speed: float = 0.1  # [m/s] fastest approach allowed at sight_activation
    viewpoint_gain: float = 3.0  # [1/s] the applied viewpoint offset's rate per radian short
    viewpoint_speed: float = 0.2  # [m/s] fastest tangential camera speed the viewpoint asks

    def __post_init__(self) -> None:
        if not (
            self.influence_distance
            > self.constraint_distance
            > self.slow_distance
            > self.stop_distance
            >= 0.0
        ):
            raise ControlError("collision distances must nest: influence > constraint > slow > stop >= 0")
        if not self.sight_influence > self.sight_activation > self.sight_margin > 0.0:
            raise ControlError("line-of-sight distances must nest: influence > activation > margin > 0")
        for name in (
            "pointing_gain",
            "zoom_gain",
            "camera_speed_cap",
            "max_increment",
            "viewpoint_gain",
            "viewpoint_speed",
        ):
            if not getattr(self, name) > 0.0:
                raise ControlError(f"{name} must be positive")
        if self.target_point not in ("tool", "wrist", "flange"):
            raise ControlError(f"unknown target point {self.target_point!r}; choose tool, wrist or flange")
