"""The weighted, damped pseudoinverse J_w⁺ = W⁻¹ Jᵀ (J W⁻¹ Jᵀ + λ² I)⁻¹.

Damping (Nakamura & Hanafusa 1986, Maciejewski & Klein 1988) grows as the smallest
singular value of the weighted Jacobian falls below ``threshold``:
λ² = (1 − (σ_min/threshold)²) λ_max², and is zero elsewhere, so away from singularities
this is the exact weighted Moore-Penrose pseudoinverse of the paper's equation (2).
"""

from __future__ import annotations

import numpy as np


def damped_weighted_pinv(
    jacobian: np.ndarray, w_inv: np.ndarray, threshold: float = 0.04, max_damping: float = 0.05
) -> np.ndarray:
    """J_w⁺ (n×m) for ``jacobian`` (m×n) and the diagonal of W⁻¹ (n,)."""
    jw = jacobian * w_inv  # J W⁻¹
    gram = jw @ jacobian.T  # J W⁻¹ Jᵀ, m×m
    m = gram.shape[0]
    if m == 0:
        return np.zeros((jacobian.shape[1], 0))
    sigma_min_sq = _smallest_eigenvalue(gram)
    if sigma_min_sq < threshold**2:
        gram.flat[:: m + 1] += (1.0 - max(sigma_min_sq, 0.0) / threshold**2) * max_damping**2
    return _solve_spd(gram, jw).T


def _solve_spd(gram: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """gram⁻¹ rhs for a symmetric positive definite ``gram``; closed form up to 2×2.

    The damping keeps gram's eigenvalues at or above min(threshold², ...) > 0, so the
    closed forms are well conditioned; they skip np.linalg's per-call cost (about 10 µs,
    several times the arithmetic) on the pointing task's 2×2 system every tick.
    """
    if gram.shape[0] == 1:
        return rhs / gram[0, 0]
    if gram.shape[0] == 2:
        a, b, c = float(gram[0, 0]), float(gram[0, 1]), float(gram[1, 1])
        det = a * c - b * b
        return np.array([[c, -b], [-b, a]]) @ rhs / det
    return np.linalg.solve(gram, rhs)


def _smallest_eigenvalue(gram: np.ndarray) -> float:
    """Smallest eigenvalue of a symmetric matrix; closed form up to 2×2 (the common cases)."""
    if gram.shape[0] == 1:
        return float(gram[0, 0])
    if gram.shape[0] == 2:
        a, b, c = float(gram[0, 0]), float(gram[0, 1]), float(gram[1, 1])
        mean, half = 0.5 * (a + c), 0.5 * (a - c)
        return mean - (half * half + b * b) ** 0.5
    return float(np.linalg.eigvalsh(gram)[0])
