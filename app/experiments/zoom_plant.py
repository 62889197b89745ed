"""A light stand-in for the cell in the operator study: the camera distance as a lag.

The study runs Algorithm 1 (:class:`~app.loop.learning_camera.LearningCamera`, the real
code) thousands of times; stepping the full two-robot controller for every tick would
take most of an hour. While the GR is still and the operator corrects the zoom, the
full controller's camera distance d follows the commanded zoom c as

    ḋ = clip(k₀ (c − d), −v_max, v_max)

with k₀ the zoom task's normalised gain (6 /s, :mod:`app.control.zoom_task`) and
v_max the camera speed cap (0.25 m/s). Measured against the full controller at A, B, C
and random work points over 0.2 m/s ramps to 0.5, 1.6 and 1.0 m, this model stays
within 1 cm of it (the difference is level (a)'s repulsion holding a 0.5 m camera a
few millimetres off the structure); ``tests/experiments/test_zoom_plant.py`` checks it.

:class:`ZoomPlant` offers the members of :class:`~app.control.CellController` that
``LearningCamera`` uses (``camera.target_frame``, ``read_state()``, ``step()``), so the
same Algorithm 1 code runs over it. The GR does not move: :meth:`ZoomPlant.place_tool`
puts the tool at a visit's point, as if the operator had just driven it there.

The viewpoint (the operator study's ``--viewpoint``): the applied offset (α, β) [rad] follows
the commanded one as the viewpoint task asks it to (:mod:`app.control.viewpoint_task`),

    α̇ = k_v (Δaz − α), β̇ = k_v (Δel − β),  the tangential speed d·‖(α̇, β̇)‖ ≤ v_v,

with k_v = 3 /s and v_v = 0.2 m/s (``CameraControlParameters``): the full controller at rest
follows the command so (``tests/control/test_viewpoint_task.py`` measures it within 0.5°
away from obstacles), where no collision level takes over.

The measured tool position of a still robot is not bit-constant (encoder and kinematic
noise): the plant adds ``position_noise`` (std per axis, default 0.05 mm), drawn anew
every ``noise_every`` ticks (default 10, the policy tick: the memory is trained only
then). Without it a memory is asked about one exact point over and over, which no real
robot gives and which a nearest-neighbour memory answers with its first sample there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.control.cell_controller import CellStep

ZOOM_GAIN = 6.0  # [1/s] k₀ of CameraControlParameters.zoom_gain
CAMERA_SPEED_CAP = 0.25  # [m/s] CameraControlParameters.camera_speed_cap
VIEWPOINT_GAIN = 3.0  # [1/s] CameraControlParameters.viewpoint_gain
VIEWPOINT_SPEED = 0.2  # [m/s] CameraControlParameters.viewpoint_speed
VIEW_DIRECTION = np.array([1.0, 0.0, 0.0])  # the camera looks along +x, toward the structure
# A camera frame with that optical axis (z), its image's down (y) as near world −z as it goes.
_DOWN = np.array([0.0, 0.0, -1.0]) - (np.array([0.0, 0.0, -1.0]) @ VIEW_DIRECTION) * VIEW_DIRECTION
VIEW_ROTATION = np.column_stack(
    (np.cross(_DOWN / np.linalg.norm(_DOWN), VIEW_DIRECTION), _DOWN / np.linalg.norm(_DOWN), VIEW_DIRECTION)
)


@dataclass(frozen=True)
class _Camera:
    target_frame: str = "tool"


class ZoomPlant:
    """The camera-to-tool distance of a still GR, following the commanded zoom with a lag."""

    def __init__(
        self,
        dt: float,
        *,
        distance: float = 1.0,
        zoom_gain: float = ZOOM_GAIN,
        speed_cap: float = CAMERA_SPEED_CAP,
        position_noise: float = 5e-5,
        noise_every: int = 10,
        rng: np.random.Generator | None = None,
    ) -> None:
        """``dt`` [s] control period; ``distance`` [m] the camera's starting distance;
        ``position_noise`` [m] std of the measured tool position, per axis."""
        if not dt > 0.0 or not zoom_gain > 0.0 or not speed_cap > 0.0:
            raise ValueError("dt, zoom_gain and speed_cap must be positive")
        if position_noise < 0.0 or noise_every < 1:
            raise ValueError("position_noise must be >= 0 and noise_every >= 1")
        self.dt = dt
        self.zoom_gain = zoom_gain
        self.speed_cap = speed_cap
        self.distance = float(distance)  # [m] camera to tool
        self.viewpoint = np.zeros(2)  # [rad] the applied viewpoint offset (α, β)
        self.position_noise = position_noise
        self.noise_every = noise_every
        self.rng = rng or np.random.default_rng(0)
        self.tool_position = np.zeros(3)  # [m] world, where the GR stopped
        self._measured = np.zeros(3)  # [m] the tool position as measured
        self._ticks = 0
        self.camera = _Camera()
        self._zeros6 = np.zeros(6)
        self._zeros9 = np.zeros(9)

    def place_tool(self, position: np.ndarray) -> None:
        """Put the GR tool at ``position`` [m] (the GR's travel is not simulated)."""
        self.tool_position = np.array(position, dtype=float)
        self._measured = self.tool_position.copy()
        self._ticks = 0

    def read_state(self) -> ZoomPlant:
        """The state, which answers ``frame_position`` like a cell configuration."""
        return self

    def frame_position(self, frame: str) -> np.ndarray:
        """The measured tool position [m] for any frame: the camera follows the tool point."""
        return self._measured.copy()

    def step(
        self,
        gr_axes: np.ndarray,
        zoom_distance: float,
        *,
        move_gr: bool = True,
        move_fr: bool = True,
        configuration: object = None,
        viewpoint: tuple[float, float] | None = None,
    ) -> CellStep:
        """One tick toward ``zoom_distance`` [m] and ``viewpoint`` [rad]; the GR axes (and
        the state already read, ``configuration``) are ignored: the GR is still."""
        measured = self.distance
        rate = 0.0
        if move_fr:
            rate = min(max(self.zoom_gain * (zoom_distance - measured), -self.speed_cap), self.speed_cap)
        self.distance = measured + rate * self.dt
        applied = (float(self.viewpoint[0]), float(self.viewpoint[1]))
        if move_fr and (viewpoint is not None or self.viewpoint.any()):
            wanted = np.zeros(2) if viewpoint is None else np.asarray(viewpoint, dtype=float)
            rates = VIEWPOINT_GAIN * (wanted - self.viewpoint)
            speed = measured * float(np.linalg.norm(rates))
            if speed > VIEWPOINT_SPEED:
                rates *= VIEWPOINT_SPEED / speed
            self.viewpoint = self.viewpoint + rates * self.dt
        tool = self._measured
        self._ticks += 1
        if self.position_noise and self._ticks % self.noise_every == 0:
            self._measured = self.tool_position + self.rng.normal(0.0, self.position_noise, 3)
        return CellStep(
            fr_q=self._zeros6,
            gr_q=self._zeros9,
            camera_position=tool - measured * VIEW_DIRECTION,
            camera_direction=VIEW_DIRECTION,
            camera_rotation=VIEW_ROTATION,
            target_position=tool,
            tool_position=tool,
            tool_velocity=np.zeros(3),
            pointing_error_deg=0.0,
            zoom_distance=measured,
            fr_clearance=np.inf,
            gr_clearance=np.inf,
            fr_velocity=self._zeros6,
            gr_velocity=self._zeros9,
            active_constraints=0,
            fr_monitor_scale=1.0,
            gr_monitor_scale=1.0,
            viewpoint_offset=applied,
        )
