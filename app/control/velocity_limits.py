"""Velocity-level limits: joint positions with margins, joint speeds, Cartesian speed, increment.

Applied to every command before it reaches a servo:

1. position: joint i may move toward a limit at most ``gain (q_limit ∓ margin − q_i)/dt``,
   so it slows down and stops ``margin`` short of the URDF limit (component-wise clamp).
   The controllers first take joints that would hit this bound out of their solve
   (in :meth:`VelocityLimits.saturated_solve`, saturation in the null space as in Flacco, De Luca
   and Khatib 2012), so the clamp rarely has to bend a task;
2. speed: the null-space part of the command is cut first, then the whole command is
   scaled uniformly (its direction kept), so that no joint exceeds its URDF speed limit,
   no joint moves more than ``max_increment`` per tick (the paper's maximum-increment
   parameter, section 4) and the given Cartesian point moves no faster than
   ``cartesian_speed_cap`` (250 mm/s: the reduced speed of ISO 10218-1).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numpy as np

Solution = TypeVar("Solution")
SATURATION_PASSES = 3  # solves at most per tick: joints at their bound leave the solve


class VelocityLimits:
    """The limits of one robot."""

    def __init__(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        velocity_limit: np.ndarray,
        *,
        margin: float,
        cartesian_speed_cap: float,
        max_increment: float,
        gain: float = 0.5,
    ) -> None:
        self.lower = np.asarray(lower, dtype=float) + margin
        self.upper = np.asarray(upper, dtype=float) - margin
        self.velocity_limit = np.asarray(velocity_limit, dtype=float)
        self.cartesian_speed_cap = cartesian_speed_cap  # [m/s]
        self.max_increment = max_increment  # [rad] or [m] per tick
        self.gain = gain  # share of the remaining range that one tick may use

    def position_bounds(self, q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest joint velocity the position limits allow this tick."""
        high = np.maximum(self.gain * (self.upper - q) / dt, 0.0)
        low = np.minimum(self.gain * (self.lower - q) / dt, 0.0)
        return low, high

    def clamp(self, q: np.ndarray, velocity: np.ndarray, dt: float) -> np.ndarray:
        """``velocity`` within this tick's position bounds (a new array)."""
        return _within(velocity, *self.position_bounds(q, dt))

    def saturated_solve(
        self,
        q: np.ndarray,
        dt: float,
        linear_jacobian: np.ndarray | None,
        w_inv: np.ndarray,
        solve: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, Solution]],
    ) -> tuple[np.ndarray, Solution]:
        """Solve, take the joints that would cross their position bound out, solve again.

        ``solve(w_inv)`` answers (primary, secondary, solution) for the diagonal of W⁻¹,
        where a zero keeps that joint still (saturation in the null space, Flacco, De Luca
        and Khatib 2012). Returns the limited joint velocity and the last solution.
        """
        low, high = self.position_bounds(q, dt)  # the same for every pass
        for _ in range(SATURATION_PASSES):
            primary, secondary, solution = solve(w_inv)
            wanted = self.speed_scaled(primary, secondary, dt, linear_jacobian)
            blocked = _outside(wanted, low, high) & (w_inv > 0.0)
            if not blocked.any():
                break
            w_inv = np.where(blocked, 0.0, w_inv)
        return _within(wanted, low, high), solution

    def apply(
        self,
        q: np.ndarray,
        primary: np.ndarray,
        secondary: np.ndarray | None,
        dt: float,
        linear_jacobian: np.ndarray | None,
    ) -> np.ndarray:
        """The limited joint velocity (a new array) for ``primary + secondary``.

        Speed limits cut the ``secondary`` (null-space) part first: it is scaled by the
        largest α in [0, 1] with which the sum obeys them; only if the primary part alone
        breaks them is the whole command scaled down, its direction kept. Position bounds
        then clamp each joint.
        """
        return self.clamp(q, self.speed_scaled(primary, secondary, dt, linear_jacobian), dt)

    def speed_scaled(
        self,
        primary: np.ndarray,
        secondary: np.ndarray | None,
        dt: float,
        linear_jacobian: np.ndarray | None,
    ) -> np.ndarray:
        """``primary + α secondary`` within the speed limits, scaled down whole if need be."""
        speed_limit = np.minimum(self.velocity_limit, self.max_increment / dt)
        total = primary if secondary is None else primary + secondary
        peak = self._peak(total, speed_limit, linear_jacobian)
        if peak <= 1.0:
            return total
        if secondary is not None:
            alpha = self._secondary_share(primary, secondary, speed_limit, linear_jacobian)
            total = primary + alpha * secondary
            peak = self._peak(total, speed_limit, linear_jacobian)
        return total / peak if peak > 1.0 else total

    def _peak(
        self, velocity: np.ndarray, speed_limit: np.ndarray, linear_jacobian: np.ndarray | None
    ) -> float:
        """Largest ratio of a speed to its limit (≤ 1 when within all of them)."""
        peak = float((np.abs(velocity) / speed_limit).max())
        if linear_jacobian is not None:
            linear = linear_jacobian @ velocity
            peak = max(peak, float(linear @ linear) ** 0.5 / self.cartesian_speed_cap)
        return peak

    def _secondary_share(
        self,
        primary: np.ndarray,
        secondary: np.ndarray,
        speed_limit: np.ndarray,
        linear_jacobian: np.ndarray | None,
    ) -> float:
        """Largest α in [0, 1] with |p + α s| within the speed limits (0 if p alone breaks them)."""
        # Joint speeds: −L ≤ p_i + α s_i ≤ L, linear in α.
        alpha = 1.0
        rising, falling = secondary > 0.0, secondary < 0.0
        if rising.any():
            alpha = min(alpha, float(np.min((speed_limit[rising] - primary[rising]) / secondary[rising])))
        if falling.any():
            alpha = min(alpha, float(np.min((speed_limit[falling] + primary[falling]) / -secondary[falling])))
        if linear_jacobian is not None:
            # ‖a + α b‖ ≤ c: the larger root of |b|²α² + 2a·bα + |a|² − c² = 0.
            a, b = linear_jacobian @ primary, linear_jacobian @ secondary
            bb, ab = float(b @ b), float(a @ b)
            rest = float(a @ a) - self.cartesian_speed_cap**2
            if bb > 1e-15:
                disc = ab * ab - bb * rest
                alpha = min(alpha, (-ab + np.sqrt(disc)) / bb if disc >= 0 else 0.0)
        return max(0.0, alpha)


def _outside(velocity: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Joints whose ``velocity`` is outside [low, high]."""
    return (velocity > high + 1e-12) | (velocity < low - 1e-12)


def _within(velocity: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """``velocity`` clamped to [low, high] (a new array).

    low ≤ 0 ≤ high, so a joint already past its margin may only move back. (np.minimum
    and np.maximum: np.clip costs several times more on arrays this small.)
    """
    return np.minimum(np.maximum(velocity, low), high)
