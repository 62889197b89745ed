"""Collision avoidance, level (a): a repulsive joint velocity inside the influence distance.

For each pair nearer than ``influence`` [m], the body point is pushed along the escape
direction n with a strength that grows quadratically from 0 at ``influence`` to ``gain``
at ``inner`` (level (b)'s distance): F_rep = Σ gain ((d_i − d)/(d_i − d_b))² J_pᵀ n.
It is added to F_d in the null space of the pointing task, so it never disturbs pointing.
"""

from __future__ import annotations

import numpy as np

from app.control.proximity_points import ProximityRow


class RepulsionLevel:
    """Level (a): steer the redundancy away from obstacles, pointing untouched."""

    def __init__(self, influence: float, inner: float, gain: float) -> None:
        self.influence = influence  # [m]
        self.inner = inner  # [m]
        self.gain = gain  # [m/s] escape speed asked for at ``inner``

    def compute_velocity(self, rows: list[ProximityRow], dof: int) -> np.ndarray:
        """The repulsive joint velocity (dof,), zero when nothing is within ``influence``."""
        velocity = np.zeros(dof)
        span = self.influence - self.inner
        for near in rows:
            if near.distance < self.influence:
                depth = min(1.0, (self.influence - near.distance) / span)
                velocity += self.gain * depth**2 * near.row
        return velocity
