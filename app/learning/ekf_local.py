"""Local (decoupled) extended Kalman filter for the M-RAN units, EMRAN-like.

The paper's EKF (equations (13)-(16)) keeps one covariance P over every
parameter of the network, so one step costs O(D²) with D = 1 + K(2N+1). This
filter keeps instead one (2N+1)×(2N+1) block P_k per unit, over that unit's
parameters θ_k = [α_k, μ_kᵀ, diag(Σ_k)ᵀ] (the ordering of (13)), and a scalar
variance for the bias α0 when the bias is learnt. Cross-covariances between
units are taken as zero (the decoupled EKF of Puskorius and Feldkamp, 1991).

A step updates only the active units A (at least the winner, the unit nearest
to the sample, as in EMRAN: Li, Sundararajan and Saratchandran, 2000). With
a_k = ∂f/∂θ_k the gradient of unit k, the joint update of (14)-(16) restricted
to A with block-diagonal P is

    s   = R + Σ_{k∈A} a_kᵀ P_k a_k        (+ the bias variance p_b if learnt)
    θ_k ← θ_k + e · P_k a_k / s           (14), (15)
    P_k ← P_k − (P_k a_k)(P_k a_k)ᵀ / s + Q I     (16), dropping cross terms

(and α0 ← α0 + e p_b / s, p_b ← p_b − p_b² / s + Q). The symmetric form of the
covariance update keeps every block exactly symmetric. Q is added only to the
blocks that took part in the step: a unit far from the samples keeps its
covariance, so a place taught long ago is not made "uncertain" (and easy to
overwrite) by teaching elsewhere. The diagonal of P0 and Q may be scaled per
parameter (``width_scaled`` in :mod:`app.learning.mran`). The active set is
the winner plus up to ``n_active − 1`` other units whose response φ_k(x) is
at least ``active_response``, largest first. One step costs the responses
needed for the nearest-unit search plus O(|A|·(2N+1)²), independent of K;
memory per unit is constant: (2N+1)² numbers, 49 for N = 3.
"""

from __future__ import annotations

import math

import numpy as np

from app.learning.errors import MRANError
from app.learning.gaussian_layer import GaussianLayer
from app.learning.packed_symmetric import pack, packed_size, unpack
from app.learning.state_fields import (
    as_finite_array,
    require_covariance,
    require_keys,
    require_mapping,
)

#: A step whose innovation variance R + aᵀPa (+ the bias variance) is not above this share
#: of R is not taken: with P a covariance it is at least R, so only a P that is none along
#: a (an imported state within the import check's round-off jitter, at a tiny R or a huge
#: variance) gets there, and its square root would fail or its gain explode inside a
#: control tick. The network stays as it was.
NO_STEP_BELOW = 0.5


class LocalEKF:
    """Per-unit covariance blocks and the decoupled EKF step over active units."""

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
        n_active: int,
        active_response: float,
    ) -> None:
        """Start with no unit; the arguments are the MRAN hyper-parameters of the same name."""
        self._n = n_unit_params
        self._r = r
        self._q = q
        self._p0 = p0
        self._scaled = width_scaled
        self._min_width = min_width
        self._n_active = n_active
        self._active_response = active_response
        self._set_blocks(np.zeros((0, n_unit_params, n_unit_params)))
        self._bias_var: float | None = p0 if learn_bias else None

    def _set_blocks(self, blocks: np.ndarray) -> None:
        self._blocks = blocks
        # A (K, n²) view: the diagonal of block i is _flat[i, ::n+1], a basic slice.
        self._flat = blocks.reshape(blocks.shape[0], self._n * self._n)

    def add_units(self, layer: GaussianLayer, m: int) -> None:
        """Give the last m units of ``layer`` the block p0·diag(scales) (p0·I in the paper)."""
        scales2 = layer.variance_scales(slice(layer.n_units - m, None), self._scaled)
        blocks = np.zeros((m, self._n, self._n))
        diag = np.arange(self._n)
        blocks[:, diag, diag] = self._p0 * scales2.T
        self._set_blocks(np.concatenate([self._blocks, blocks]))

    def remove_units(self, keep: np.ndarray) -> None:
        """Drop the blocks of the units where ``keep`` is False."""
        self._set_blocks(self._blocks[keep])

    def adjust(
        self,
        layer: GaussianLayer,
        error: float,
        d: np.ndarray | None,
        phi: np.ndarray | None,
        nearest: int,
    ) -> float:
        """One EKF step on the active units of ``layer`` (changed in place); returns Δα0.

        ``d`` = x − μ (N, K) and ``phi`` (K,) are the layer's responses at the
        sample (None without units), ``nearest`` the winner.
        """
        if not layer.n_units:
            empty = np.zeros((self._n, 0))
            return self.step(np.zeros(0, np.intp), empty, empty, error)[1]
        assert d is not None and phi is not None  # responses exist wherever units do
        if self._n_active == 1:
            grad = layer.gradient(nearest, d, phi)
            q_diag = layer.q_diagonal(nearest, self._q, self._scaled)
            step, bias_step = self.step_one(nearest, grad, q_diag, error)
            layer.add_to_unit(nearest, step, self._min_width)
            return bias_step
        rows = self._active_rows(phi, nearest)
        grads = layer.gradients(rows, d, phi)
        scales2 = layer.variance_scales(rows, self._scaled)
        step, bias_step = self.step(rows, grads, scales2, error)
        layer.add_to_units(rows, step, self._min_width)
        return bias_step

    def _active_rows(self, phi: np.ndarray, nearest: int) -> np.ndarray:
        """The winner, then up to n_active − 1 others with φ ≥ active_response, largest first."""
        others = np.flatnonzero(phi >= self._active_response)
        others = others[others != nearest]
        if others.shape[0] > self._n_active - 1:
            others = others[np.argsort(-phi[others], kind="stable")[: self._n_active - 1]]
        return np.concatenate([[nearest], others]).astype(np.intp)

    def _bias_gain(self, s: float, error: float) -> float:
        if self._bias_var is None:
            return 0.0
        step = error * self._bias_var / s
        self._bias_var = self._bias_var - self._bias_var**2 / s + self._q
        return step

    def step_one(
        self, i: int, grad: np.ndarray, q_diag: np.ndarray, error: float
    ) -> tuple[np.ndarray, float]:
        """The EKF step with the winner unit ``i`` alone (EMRAN).

        ``grad`` = ∂f/∂θ_i and ``q_diag``, the Q added to each parameter's
        variance (Q for all in the paper), are (2N+1,). Returns (Δθ_i, Δα0).
        """
        block = self._blocks[i]
        pa = block @ grad
        s = self._r + float(grad @ pa)
        if self._bias_var is not None:
            s += self._bias_var
        if not s > NO_STEP_BELOW * self._r:  # P is no covariance along grad: see the const
            return np.zeros_like(grad), 0.0
        u = pa * (1.0 / math.sqrt(s))
        block -= np.multiply.outer(u, u)
        self._flat[i, :: self._n + 1] += q_diag
        pa *= error / s
        return pa, self._bias_gain(s, error)

    def step(
        self, rows: np.ndarray, grads: np.ndarray, scales2: np.ndarray, error: float
    ) -> tuple[np.ndarray, float]:
        """One EKF step on the units ``rows`` (any number, also none).

        ``grads`` and ``scales2`` are (2N+1, len(rows)), one column per unit.
        Returns (Δθ (2N+1, len(rows)), Δα0).
        """
        blocks = self._blocks[rows]
        a = grads.T
        pa = np.matmul(blocks, a[:, :, None])[:, :, 0]
        s = self._r + float(np.vdot(a, pa))
        if self._bias_var is not None:
            s += self._bias_var
        if not s > NO_STEP_BELOW * self._r:  # P is no covariance along a: see the const
            return np.zeros_like(grads), 0.0
        u = pa * (1.0 / math.sqrt(s))
        blocks -= u[:, :, None] * u[:, None, :]
        diag = np.arange(self._n)
        blocks[:, diag, diag] += self._q * scales2.T
        self._blocks[rows] = blocks
        return (pa * (error / s)).T, self._bias_gain(s, error)

    def covariance(self) -> np.ndarray:
        """A copy of the per-unit blocks, shape (K, 2N+1, 2N+1)."""
        return self._blocks.copy()

    def copy(self) -> LocalEKF:
        """An independent copy."""
        twin = object.__new__(LocalEKF)
        twin.__dict__.update(self.__dict__)
        twin._set_blocks(self._blocks.copy())
        return twin

    def to_state(self) -> dict:
        """JSON-safe covariance: packed upper triangle of each block."""
        return {
            "blocks": pack(self._blocks).tolist(),
            "bias_variance": self._bias_var,
        }

    def load_state(self, state: dict, n_units: int) -> None:
        """Replace the covariance by a ``to_state`` dict, validated first."""
        fields = ("blocks", "bias_variance")
        require_keys(require_mapping(state, "covariance"), fields, "covariance")
        raw = state["blocks"]
        if n_units == 0 and isinstance(raw, (list, tuple)) and not raw:
            raw = np.zeros((0, packed_size(self._n)))
        blocks = as_finite_array({"blocks": raw}, "blocks", (n_units, packed_size(self._n)))
        blocks = unpack(blocks, self._n)
        require_covariance(blocks, "covariance.blocks")
        bias_var = state["bias_variance"]
        if (bias_var is None) != (self._bias_var is None):
            raise MRANError("covariance.bias_variance must be a number exactly when learn_bias")
        if bias_var is not None:
            bias_var = float(as_finite_array(state, "bias_variance", ()))
            if bias_var < 0.0:
                raise MRANError("covariance.bias_variance is negative")
        self._set_blocks(blocks)
        self._bias_var = bias_var
