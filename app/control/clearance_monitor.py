"""Collision avoidance, level (c): an independent monitor on the final command.

Whatever the solver asked, each near pair may approach at most at
``v_max (d − d_stop)/(d_slow − d_stop)`` (clipped to [0, v_max]): full speed at
``slow_distance``, zero at ``stop_distance``. The whole command is scaled by the largest
factor that keeps every pair within its allowance, so the direction of motion is kept
and motion that opens a gap is never held back. The monitor shares no code with the
solver's levels (a) and (b): it is the last line if they fail.
"""

from __future__ import annotations

import numpy as np

from app.control.proximity_points import ProximityRow


class ClearanceMonitor:
    """Level (c): scale the command to zero before the minimum clearance."""

    def __init__(self, stop_distance: float, slow_distance: float, max_approach_speed: float):
        if not 0.0 <= stop_distance < slow_distance:
            raise ValueError("need 0 <= stop_distance < slow_distance")
        self.stop_distance = stop_distance  # [m]
        self.slow_distance = slow_distance  # [m]
        self.max_approach_speed = max_approach_speed  # [m/s]

    def allowed_approach(self, distance: float) -> float:
        """Highest approach speed [m/s] allowed at ``distance``."""
        ratio = (distance - self.stop_distance) / (self.slow_distance - self.stop_distance)
        return self.max_approach_speed * min(1.0, max(0.0, ratio))

    def scale(self, rows: list[ProximityRow], velocity: np.ndarray) -> float:
        """The factor in [0, 1] to multiply ``velocity`` by."""
        factor = 1.0
        for near in rows:
            if near.distance >= self.slow_distance:
                continue
            approach = -float(near.row @ velocity)  # > 0 when closing the gap
            if approach > 0.0:
                factor = min(factor, self.allowed_approach(near.distance) / approach)
        return factor
