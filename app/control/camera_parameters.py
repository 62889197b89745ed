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

    def __post_init__(self) -> None:
        if not (
            self.influence_distance > self.constraint_distance > self.slow_distance
            > self.stop_distance >= 0.0
        ):
            raise ControlError(
                "collision distances must nest: influence > constraint > slow > stop >= 0"
            )
        for name in ("pointing_gain", "zoom_gain", "camera_speed_cap", "max_increment"):
            if not getattr(self, name) > 0.0:
                raise ControlError(f"{name} must be positive")
        if self.target_point not in ("tool", "wrist", "flange"):
            raise ControlError(
                f"unknown target point {self.target_point!r}; choose tool, wrist or flange"
            )
