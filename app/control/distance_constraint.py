"""Collision avoidance, level (b): a distance constraint with priority over pointing.

Inside ``activation`` [m] the distance of a pair may not shrink: the constraint asks
ḋ ≥ push · (d_b − d)/d_b ≥ 0 (a gentle push back out). A pair becomes an active task only
when the unconstrained solution would break its inequality; then the solver stacks it
above the pointing task (task priority), and pointing uses what freedom is left.
"""

from __future__ import annotations

import numpy as np

from app.control.proximity_points import ProximityRow


class DistanceConstraintLevel:
    """Level (b): an inequality on ḋ for each pair inside ``activation``."""

    def __init__(self, activation: float, push_speed: float, max_active: int = 3) -> None:
        self.activation = activation  # [m]
        self.push_speed = push_speed  # [m/s] at zero distance
        self.max_active = max_active  # most constraints stacked at once (nearest first)

    def minimum_rate(self, distance: float) -> float:
        """The smallest allowed ḋ [m/s] at ``distance``."""
        return self.push_speed * max(0.0, self.activation - distance) / self.activation

    def violated(self, rows: list[ProximityRow], velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows (k×dof) and rates (k,) of the constraints ``velocity`` breaks, nearest first."""
        chosen = [
            (near.row, self.minimum_rate(near.distance))
            for near in rows
            if near.distance < self.activation and near.row @ velocity < self.minimum_rate(near.distance)
        ][: self.max_active]
        if not chosen:
            return np.zeros((0, velocity.shape[0])), np.zeros(0)
        return np.array([r for r, _ in chosen]), np.array([v for _, v in chosen])
