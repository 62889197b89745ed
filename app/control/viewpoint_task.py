"""The viewpoint task: where on the sphere around the target point the camera looks from.

The paper's future work (section 6.1) places the camera "on a virtual manifold around the
TCP of the operation manipulator". Here the manifold is the sphere of the zoom distance
around the target point p (the tool point by default), and the operator's two extra
parameters are angles on it.

**Direction and angles.** w = (x_c − p)/‖x_c − p‖ is the unit direction from the target
point to the camera origin x_c, in world axes. Its azimuth is the angle about the world
z axis, az = atan2(w_y, w_x), its elevation the angle above the horizontal,
el = asin(w_z). For a camera velocity v (world), with r = ‖x_c − p‖ and the unit tangents
t_az = (−sin az, cos az, 0) and t_el = (−sin el cos az, −sin el sin az, cos el),

    daz/dt = t_azᵀ v / (r cos el),   del/dt = t_elᵀ v / r,   dr/dt = wᵀ v

(the target's own motion aside).

**Nominal view.** The pointing task and the zoom fix the camera's aim and its distance to
the target, not this direction: it is whatever the controller's weighted minimum-norm
null-space motion carries it to along the tool's path, and it depends on that path (no
place has its own direction). The *nominal view* is the direction from the target point to
the camera that today's controller (pointing, zoom, collision, limit and line-of-sight
levels, without this task) gives at each tick. The viewpoint offsets (Δaz, Δel) [rad] are
angles relative to it. The controller keeps the *applied* offset (α, β) as its state: the
integral of the azimuth and elevation rates that this task itself contributes (the rates
its F_v gives in the null space of pointing, times the share of the null-space command
that reaches the joints after the speed limits and the monitor). What the levels above
do meanwhile (a repulsion that holds the camera back, a joint at its bound) moves the
nominal view, not (α, β): the offset never winds up past what the task achieved. The
nominal view is then the measured direction turned back by (α, β), and the task drives
(α, β) toward the commanded offsets:

    dα/dt = k (Δaz − α),   dβ/dt = k (Δel − β),   dr/dt = 0 from this task,

as tangential camera speeds (m/s, at most ``max_speed``): r cos el · dα/dt along t_az,
r · dβ/dt along t_el, and none along w (the zoom keeps the distance). The task's joint
velocity is F_v = Aᵀ y with A = [t_az, t_el, w]ᵀ J_v; y is chosen so that, projected like
the zoom's F_d into the null space of pointing, A P W⁻¹ F_v gives exactly these speeds.
It is added to the null-space term of equation (2), at the lowest priority: below pointing,
and under whatever collision constraint or line-of-sight inequality the solver stacks
(those then take what they need; the task gets the rest), and the speed limits cut it
first together with the zoom.

**Today's controller.** While both commanded offsets and the applied offset are 0 the
task is not added at all: the controller is today's, bit for bit. When the commanded
offsets return to 0 the task brings (α, β) back to 0, and once both are within
:data:`SETTLED_OFFSET` it is removed again and (α, β) reset to 0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.control.pointing_task import LineOfSight

#: [rad] an applied offset this small (0.0057°, 0.1 mm at 1 m) with nothing commanded
#: counts as none: the task is removed.
SETTLED_OFFSET = 1e-4
#: Floor of the eigenvalues of A P W⁻¹ Aᵀ in the solve for y [m²]: along a direction the
#: null space can hardly move the camera (an arm stretched out, a joint at its bound) the
#: task asks proportionally less instead of spinning joints, as the zoom's floor
#: (``_MIN_ZOOM_RATE`` of the solver) does; the eigenvalues are 0.03-0.4 in usual poses.
_MIN_EIGENVALUE = 0.01
#: cos el below this (the camera within 78° of straight above or below the target): the
#: azimuth is hardly defined there, its rate is not asked for.
_MIN_COS_ELEVATION = 0.2


def direction_angles(camera_position: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """(azimuth, elevation) [rad] of the direction from ``target`` to ``camera_position``."""
    w = np.asarray(camera_position, dtype=float) - np.asarray(target, dtype=float)
    w = w / max(float(np.linalg.norm(w)), 1e-12)
    return math.atan2(w[1], w[0]), math.asin(max(-1.0, min(1.0, float(w[2]))))


@dataclass(frozen=True)
class ViewpointDemand:
    """This tick's viewpoint: the joint velocity to add and the rates it stands for."""

    velocity: np.ndarray  # F_v (dof,), to add to the null-space term
    rates: np.ndarray  # (dα/dt, dβ/dt) [rad/s] that F_v gives in the null space of pointing


class ViewpointTask:
    """Turn the camera about the target point by commanded angles, at the lowest priority."""

    def __init__(self, gain: float, max_speed: float) -> None:
        if not gain > 0.0 or not max_speed > 0.0:
            raise ValueError("the viewpoint gain and speed must be positive")
        self.gain = gain  # k [1/s]
        self.max_speed = max_speed  # [m/s] fastest tangential camera speed asked for

    def rows(self, sight: LineOfSight, camera_jacobian: np.ndarray) -> tuple[np.ndarray, float]:
        """A (3×n): the camera's speed along t_az, t_el and w per joint velocity [m/rad],
        and cos el (0 when the azimuth is not defined)."""
        w = -sight.u_world  # from the target to the camera
        horizontal = math.hypot(w[0], w[1])
        cos_el = horizontal
        t_az = (
            np.array([-w[1], w[0], 0.0]) / horizontal if horizontal > 1e-9 else np.array([0.0, 1.0, 0.0])
        )  # straight above or below: any horizontal
        t_el = np.cross(w, t_az)  # (−sin el cos az, −sin el sin az, cos el)
        basis = np.stack([t_az, t_el, w])
        return basis @ camera_jacobian[:3], cos_el if cos_el >= _MIN_COS_ELEVATION else 0.0

    def demand(
        self,
        sight: LineOfSight,
        camera_jacobian: np.ndarray,
        offset_error: np.ndarray,
        project: Callable[[np.ndarray], np.ndarray],
        w_inv: np.ndarray,
    ) -> ViewpointDemand:
        """F_v for the offset error (Δaz − α, Δel − β) [rad]; ``project`` and ``w_inv`` as
        in the solver: v ↦ (I − J_w⁺ J_t) v, equation (2)'s P, and W⁻¹."""
        a, cos_el = self.rows(sight, camera_jacobian)
        rates = self.gain * np.asarray(offset_error, dtype=float)
        if cos_el == 0.0:
            rates[0] = 0.0
        speeds = np.array([rates[0] * sight.distance * cos_el, rates[1] * sight.distance, 0.0])
        norm = float(np.linalg.norm(speeds))
        if norm > self.max_speed:
            speeds *= self.max_speed / norm
        projected = project(w_inv[:, None] * a.T)  # P W⁻¹ Aᵀ (n×3), P is linear
        gram = a @ projected
        values, vectors = np.linalg.eigh(gram)
        y = vectors @ ((vectors.T @ speeds) / np.maximum(values, _MIN_EIGENVALUE))
        given = gram @ y  # the speeds F_v gives, less than asked along a weak direction
        rates = np.array(
            [given[0] / (sight.distance * cos_el) if cos_el else 0.0, given[1] / max(sight.distance, 1e-6)]
        )
        return ViewpointDemand(a.T @ y, rates)
