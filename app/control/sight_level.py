"""Occlusion avoidance: keep the line of sight to the tool clear, below pointing in priority.

Built as the collision levels (a) and (b) are, on the line-of-sight clearance c of each
body near the capsule (:mod:`app.control.sight_rows`: ċ = row · q̇ + ċ_ff):

- a repulsion inside ``influence``: the camera-side point is pushed along the escape
  normal, quadratically from 0 at ``influence`` to ``gain`` at ``margin``,
  F = Σ gain ((c_i − c)/(c_i − c_m))² rowᵀ, added to the zoom's F_d in the null space of
  pointing;
- inside ``activation``, an inequality on the rate, the velocity damper of Faverjon and
  Tournassoud (1987): ċ ≥ −v_a (c − c_m)/(c_a − c_m), so the clearance may approach the
  margin ever more slowly, never cross it, and is pushed back out if it is under it. A
  body's inequality becomes a task only when the solution breaks it; the solver then
  stacks it under pointing (which it must not disturb) and above the zoom.
"""

from __future__ import annotations

import numpy as np

from app.control.sight_rows import SightRow


class SightAvoidanceLevel:
    """Repulsion and rate inequality on the line-of-sight clearance."""

    def __init__(
        self,
        margin: float,
        activation: float,
        influence: float,
        gain: float,
        approach_speed: float,
        max_active: int = 2,
    ) -> None:
        if not influence > activation > margin:
            raise ValueError("need influence > activation > margin")
        self.margin = margin  # [m] clearance kept
        self.activation = activation  # [m] the inequality acts inside this
        self.influence = influence  # [m] the repulsion starts here
        self.gain = gain  # [m/s] escape speed asked for at the margin
        self.approach_speed = approach_speed  # [m/s] fastest approach allowed at ``activation``
        self.max_active = max_active  # most inequalities stacked at once (nearest first)

    def compute_velocity(self, rows: list[SightRow], dof: int) -> np.ndarray:
        """The repulsive joint velocity (dof,), zero when nothing is within ``influence``."""
        velocity = np.zeros(dof)
        span = self.influence - self.margin
        for near in rows:
            if near.clearance < self.influence:
                depth = min(1.0, (self.influence - near.clearance) / span)
                velocity += self.gain * depth**2 * near.row
        return velocity

    def minimum_rate(self, clearance: float) -> float:
        """The smallest allowed ċ [m/s] at ``clearance`` [m] (positive under the margin)."""
        return -self.approach_speed * (clearance - self.margin) / (self.activation - self.margin)

    def violated(self, rows: list[SightRow], velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows (k×dof) and the FR's share of the rates (k,) of the inequalities that
        ``velocity`` breaks, nearest first: row · q̇ ≥ ċ_min − ċ_ff.

        Each row and its rate are divided by the row's norm: the same equation, but the
        camera-side lever (1 − s) no longer makes the damped solve treat a small row as a
        singularity.
        """
        chosen = []
        for near in rows:
            if near.clearance >= self.activation:
                continue
            needed = self.minimum_rate(near.clearance) - near.feed_forward
            size = float(np.linalg.norm(near.row))
            if near.row @ velocity < needed and size > 1e-9:
                chosen.append((near.row / size, needed / size))
            if len(chosen) == self.max_active:
                break
        if not chosen:
            return np.zeros((0, velocity.shape[0])), np.zeros(0)
        return np.array([r for r, _ in chosen]), np.array([v for _, v in chosen])
