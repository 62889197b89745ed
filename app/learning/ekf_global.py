"""Global extended Kalman filter over all M-RAN parameters (the paper's EKF).

The parameters are those of equation (13): α0 (when the bias is learnt) and,
for every unit, θ_k = [α_k, μ_kᵀ, diag(Σ_k)ᵀ]. With a = ∇_w f(x) and the prior
error e = y − f(x), one step is

    k = P a / (R + aᵀ P a)          (15)
    w ← w + e k                      (14)
    P ← (I − k aᵀ) P + Q I           (16)

written in the equivalent symmetric form P ← P − u uᵀ + Q I with
u = P a / sqrt(R + aᵀ P a), which keeps P exactly symmetric. When a unit is
added P grows by the block p0·I with zero cross-covariances. (The network may
scale the diagonal of p0·I and Q·I per parameter; see ``width_scaled`` in
:mod:`app.learning.mran`.)

Inside P the parameters are grouped by kind, [α0, α_1..α_K, μ_11..μ_K1, …,
σ_1N..σ_KN], the row-major order of the layer's (2N+1, K) array: a
permutation of (13), which changes nothing in the filter and saves two
transposes per step. P has (b + K(2N+1))² entries (b = 1 with a learnt
bias): at K = 1000 and N = 3 that is 7001² × 8 B ≈ 392 MB, and one step is
O(D²). Q is added to every parameter, as in (16), so the variance of
parameters that no sample excites grows by Q at every step.
"""

from __future__ import annotations

import math

import numpy as np

from app.learning.ekf_local import NO_STEP_BELOW
from app.learning.gaussian_layer import GaussianLayer
from app.learning.packed_symmetric import pack, packed_size, unpack
from app.learning.state_fields import (
    as_finite_array,
    require_covariance,
    require_keys,
    require_mapping,
)


class GlobalEKF:
    """One full covariance over every learnt parameter, and the EKF step of (14)-(16)."""

    def __init__(
        self,
        n_unit_params: int,
        *,
        r: float,
        q: float,
        p0: float,
        learn_bias: bool,
        width_scaled: bool,
        min_width: float,
        **_local_only: object,
    ) -> None:
        """Start with no unit; the arguments are the MRAN hyper-parameters of the same name."""
        self._n = n_unit_params
        self._r = r
        self._q = q
        self._p0 = p0
        self._scaled = width_scaled
        self._min_width = min_width
        self._offset = 1 if learn_bias else 0
        self._one = np.ones(1)
        self._q_bias = np.full(1, q)
        self._set_matrix(p0 * np.eye(self._offset))

    def _set_matrix(self, matrix: np.ndarray) -> None:
        self._P = matrix
        # A writable view of the diagonal (a strided slice of the flat matrix).
        self._diag = matrix.reshape(-1)[:: matrix.shape[0] + 1]

    def _positions(self, k: int, k_total: int) -> np.ndarray:
        """Indices in P of the parameters of units 0..k-1 in a network of k_total units."""
        rows = np.arange(self._n)[:, None] * k_total + np.arange(k)[None, :]
        return np.concatenate([np.arange(self._offset), self._offset + rows.ravel()])

    def add_units(self, layer: GaussianLayer, m: int) -> None:
        """Grow P by p0·diag(scales) for the last m units of ``layer`` (p0·I in the paper)."""
        scales2 = layer.variance_scales(slice(layer.n_units - m, None), self._scaled)
        k = (self._P.shape[0] - self._offset) // self._n
        d = self._P.shape[0] + scales2.size
        old = self._positions(k, k + m)
        grown = np.zeros((d, d))
        grown[np.ix_(old, old)] = self._P
        new = np.setdiff1d(np.arange(d), old)  # ascending: parameter kind, then unit
        grown[new, new] = self._p0 * scales2.ravel()
        self._set_matrix(grown)

    def remove_units(self, keep: np.ndarray) -> None:
        """Drop the rows and columns of the units where ``keep`` is False."""
        mask = np.concatenate([np.ones(self._offset, bool), np.tile(keep, self._n)])
        self._set_matrix(self._P[np.ix_(mask, mask)])

    def adjust(
        self,
        layer: GaussianLayer,
        error: float,
        d: np.ndarray | None,
        phi: np.ndarray | None,
        nearest: int,
    ) -> float:
        """One EKF step on every unit of ``layer`` (changed in place); returns Δα0.

        ``d`` = x − μ (N, K) and ``phi`` (K,) are the layer's responses at the
        sample (None without units); ``nearest`` is not used: every unit takes part.
        """
        if not layer.n_units:  # only a learnt bias
            empty = np.zeros((self._n, 0))
            return self.step(empty, empty, error)[1]
        assert d is not None and phi is not None  # responses exist wherever units do
        everything = slice(None)
        grads = layer.gradients(everything, d, phi)
        step, bias_step = self.step(grads, layer.variance_scales(everything, self._scaled), error)
        layer.add_to_all(step, self._min_width)
        return bias_step

    def step(self, grads: np.ndarray, scales2: np.ndarray, error: float) -> tuple[np.ndarray, float]:
        """One EKF step on every parameter.

        ``grads`` = ∂f/∂θ and ``scales2`` (the variance scale of Q for each
        parameter, 1 in the paper) are (2N+1, K), one column per unit.
        Returns (Δθ (2N+1, K), Δα0).
        """
        a = grads.ravel()
        q = scales2.ravel() * self._q
        if self._offset:
            a = np.concatenate([self._one, a])
            q = np.concatenate([self._q_bias, q])
        pa = self._P @ a
        s = self._r + float(a @ pa)
        if not s > NO_STEP_BELOW * self._r:  # P is no covariance along a (see the const)
            return np.zeros_like(grads), 0.0
        u = pa * (1.0 / math.sqrt(s))
        self._P -= np.multiply.outer(u, u)
        self._diag += q
        pa *= error / s
        bias_step = float(pa[0]) if self._offset else 0.0
        return pa[self._offset :].reshape(grads.shape), bias_step

    def covariance(self) -> np.ndarray:
        """A copy of the full covariance P, shape (D, D)."""
        return self._P.copy()

    def copy(self) -> GlobalEKF:
        """An independent copy."""
        twin = object.__new__(GlobalEKF)
        twin.__dict__.update(self.__dict__)
        twin._set_matrix(self._P.copy())
        return twin

    def to_state(self) -> dict:
        """JSON-safe covariance: the packed upper triangle of P."""
        return {"packed": pack(self._P).tolist()}

    def load_state(self, state: dict, n_units: int) -> None:
        """Replace the covariance by a ``to_state`` dict, validated first."""
        require_keys(require_mapping(state, "covariance"), ("packed",), "covariance")
        d = self._offset + n_units * self._n
        P = unpack(as_finite_array(state, "packed", (packed_size(d),)), d)
        require_covariance(P, "covariance.packed")
        self._set_matrix(P)
