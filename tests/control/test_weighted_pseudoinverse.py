"""The damped, weighted pseudoinverse against its defining formula."""

from __future__ import annotations

import numpy as np
import pytest

from app.control.weighted_pseudoinverse import damped_weighted_pinv

THRESHOLD, MAX_DAMPING = 0.04, 0.05


def _reference(jacobian: np.ndarray, w_inv: np.ndarray) -> np.ndarray:
    """W⁻¹Jᵀ(JW⁻¹Jᵀ + λ²I)⁻¹ with λ² from the smallest eigenvalue, by general inverses."""
    gram = jacobian @ np.diag(w_inv) @ jacobian.T
    sigma_min_sq = np.linalg.eigvalsh(gram)[0]
    damping = 0.0
    if sigma_min_sq < THRESHOLD**2:
        damping = (1.0 - max(sigma_min_sq, 0.0) / THRESHOLD**2) * MAX_DAMPING**2
    return np.diag(w_inv) @ jacobian.T @ np.linalg.inv(gram + damping * np.eye(len(gram)))


@pytest.mark.parametrize("rows", [1, 2, 3, 6])
@pytest.mark.parametrize("scale", [1.0, 0.05, 0.0])  # well conditioned, damped, singular
def test_matches_the_formula(rows: int, scale: float) -> None:
    rng = np.random.default_rng(rows * 10 + int(scale * 100))
    for _ in range(50):
        jacobian = rng.normal(size=(rows, 9))
        jacobian[-1] = jacobian[0] + scale * jacobian[-1] if rows > 1 else scale * jacobian[0]
        w_inv = rng.uniform(0.2, 1.0, size=9)
        w_inv[rng.integers(9)] = 0.0  # a joint taken out of the solve
        got = damped_weighted_pinv(jacobian, w_inv, THRESHOLD, MAX_DAMPING)
        np.testing.assert_allclose(got, _reference(jacobian, w_inv), rtol=1e-8, atol=1e-10)
        assert np.all(got[w_inv == 0.0] == 0.0)


def test_is_the_exact_weighted_pseudoinverse_away_from_singularities() -> None:
    rng = np.random.default_rng(7)
    jacobian = rng.normal(size=(2, 6))
    w_inv = rng.uniform(0.5, 1.0, size=6)
    pinv = damped_weighted_pinv(jacobian, w_inv, THRESHOLD, MAX_DAMPING)
    np.testing.assert_allclose(jacobian @ pinv, np.eye(2), atol=1e-12)
