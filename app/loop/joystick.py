"""The operator's joystick: normalised axes and the deadman (enable) button."""

from __future__ import annotations

import math
from dataclasses import dataclass

AXES = ("x", "y", "z", "yaw", "pitch", "zoom", "view_azimuth", "view_elevation")


class JoystickError(ValueError):
    """Joystick input that must not move a robot: not finite, or out of [−1, 1]."""


@dataclass(frozen=True)
class JoystickInput:
    """One reading of the joystick. Axes in [−1, 1]; ``zoom`` is the paper's j."""

    x: float = 0.0  # GR tool, world x
    y: float = 0.0  # GR tool, world y
    z: float = 0.0  # GR tool, world z
    yaw: float = 0.0  # GR tool, about world z
    zoom: float = 0.0  # zoom correction j: < 0 closer, > 0 farther
    deadman: bool = False  # enable button held
    pitch: float = 0.0  # GR tool's axis tilted up (> 0) or down (after deadman: old callers)
    # Viewpoint corrections (app.loop.learning_camera): > 0 turns the camera about the tool
    # point counter-clockwise seen from above (azimuth), or raises it (elevation).
    view_azimuth: float = 0.0
    view_elevation: float = 0.0

    def __post_init__(self) -> None:
        for name in AXES:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise JoystickError(f"axis {name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise JoystickError(f"axis {name} must be finite, got {value!r}")
            if not -1.0 <= value <= 1.0:
                raise JoystickError(f"axis {name} must be within [-1, 1], got {value!r}")

    def gr_axes(self) -> tuple[float, float, float, float, float]:
        """The GR jog axes (x, y, z, yaw, pitch)."""
        return (self.x, self.y, self.z, self.yaw, self.pitch)


NEUTRAL = JoystickInput()
