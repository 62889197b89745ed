"""The weighted, damped pseudoinverse J_w⁺ = W⁻¹ Jᵀ (J W⁻¹ Jᵀ + λ² I)⁻¹.

Damping (Nakamura & Hanafusa 1986, Maciejewski & Klein 1988) grows as the smallest
singular value of the weighted Jacobian falls below ``threshold``:
λ² = (1 − (σ_min/threshold)²) λ_max², and is zero elsewhere, so away from singularities
this is the exact weighted Moore-Penrose pseudoinverse of the paper's equation (2).

It runs several times per control tick on systems of 1 to 6 rows, where numpy.linalg's
per-call overhead is several times the arithmetic: up to 2 rows it uses closed forms,
above that LAPACK's Cholesky directly (scipy.linalg.lapack); the per-call costs are in
docs/performance.md, "Small linear systems".
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


def damped_weighted_pinv(
    jacobian: np.ndarray, w_inv: np.ndarray, threshold: float = 0.04, max_damping: float = 0.05
) -> np.ndarray:
    """J_w⁺ (n×m) for ``jacobian`` (m×n) and the diagonal of W⁻¹ (n,)."""
    jw = jacobian * w_inv  # J W⁻¹
    gram = jw @ jacobian.T  # J W⁻¹ Jᵀ, m×m
    m = gram.shape[0]
    if m == 0:
        return np.zeros((jacobian.shape[1], 0))
    sigma_min_sq = _smallest_eigenvalue_below(gram, threshold**2)
    if sigma_min_sq is not None:
        gram.flat[:: m + 1] += (1.0 - max(sigma_min_sq, 0.0) / threshold**2) * max_damping**2
    return _solve_spd(gram, jw).T


def _smallest_eigenvalue_below(gram: np.ndarray, bound: float) -> float | None:
    """The smallest eigenvalue of a symmetric matrix if it is below ``bound``, else None.

    Closed form up to 2×2; above, a Cholesky factorisation of gram − bound·I succeeds
    exactly when every eigenvalue exceeds ``bound`` (the common case: no damping), and
    only otherwise are the eigenvalues computed.
    """
    m = gram.shape[0]
    if m == 1:
        value = float(gram[0, 0])
    elif m == 2:
        a, b, c = float(gram[0, 0]), float(gram[0, 1]), float(gram[1, 1])
        mean, half = 0.5 * (a + c), 0.5 * (a - c)
        value = mean - (half * half + b * b) ** 0.5
    else:
        shifted = gram.copy()
        shifted.flat[:: m + 1] -= bound
        _, info = lapack.dpotrf(shifted, overwrite_a=1)
        if info == 0:
            return None
        eigenvalues, _, info = lapack.dsyevd(gram, compute_v=0)
        value = float(eigenvalues[0]) if info == 0 else float(np.linalg.eigvalsh(gram)[0])
    return value if value < bound else None


def _solve_spd(gram: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """gram⁻¹ rhs for a symmetric positive definite ``gram``.

    The damping keeps gram's eigenvalues at or above min(threshold², …) > 0, so the
    closed forms up to 2×2 are well conditioned; above, LAPACK's Cholesky solve.
    """
    m = gram.shape[0]
    if m == 1:
        return rhs / gram[0, 0]
    if m == 2:
        a, b, c = float(gram[0, 0]), float(gram[0, 1]), float(gram[1, 1])
        det = a * c - b * b
        return np.array([[c, -b], [-b, a]]) @ rhs / det
    _, solution, info = lapack.dposv(gram, rhs)
    return solution if info == 0 else np.linalg.solve(gram, rhs)
