"""Joint-velocity weighting from the joint limits: weighted least norm (Chan & Dubey 1995).

    H(q) = Σ_i (q_i,max − q_i,min)² / [4 (q_i,max − q_i)(q_i − q_i,min)]
    ∂H/∂q_i = (q_i,max − q_i,min)² (2q_i − q_i,max − q_i,min) / [4 (q_i,max − q_i)² (q_i − q_i,min)²]

W = diag(w_i) with w_i = 1 + |∂H/∂q_i| while joint i moves toward its nearer limit, else 1:
a joint near a limit becomes expensive to move further, and free to move back.
"""

from __future__ import annotations

import numpy as np


class JointLimitWeighting:
    """W of the weighted least-norm solution for one robot."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self._range_sq = (self.upper - self.lower) ** 2

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """∂H/∂q: grows without bound toward either limit, zero at mid-range."""
        to_upper = np.maximum(self.upper - q, 1e-6)
        to_lower = np.maximum(q - self.lower, 1e-6)
        return self._range_sq * (2.0 * q - self.upper - self.lower) / (4.0 * to_upper**2 * to_lower**2)

    def weights(self, q: np.ndarray, previous_velocity: np.ndarray) -> np.ndarray:
        """Diagonal of W: 1 + |∂H/∂q_i| for joints moving toward their nearer limit, else 1."""
        gradient = self.gradient(q)
        toward_limit = gradient * previous_velocity > 0.0
        return np.where(toward_limit, 1.0 + np.abs(gradient), 1.0)
