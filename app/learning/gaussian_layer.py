"""The hidden layer of the network: K Gaussian units of diagonal width.

Equations (3) and (5) of the paper, without the bias:

    Σ_k α_k φ_k(x),    φ_k(x) = exp(−Σ_j z_kj²),    z_kj = (x_j − μ_kj) / σ_kj,

and the gradient of unit k's output with respect to its parameters
θ_k = [α_k, μ_kᵀ, diag(Σ_k)ᵀ] (the ordering of (13)):

    ∂/∂α_k = φ_k,   ∂/∂μ_kj = 2 α_k φ_k z_kj / σ_kj,   ∂/∂σ_kj = 2 α_k φ_k z_kj² / σ_kj.

The parameters are held unit-per-column in one (2N+1, K) array, rows
[α, μ_1..μ_N, σ_1..σ_N], with caches of 1/σ and −1/σ²: a response is then a
few vectorised passes over contiguous rows of K numbers (one unit's θ_k is a
column). The caches are
always recomputed with the same floating-point operations, so a network
rebuilt from its saved state predicts bit for bit the same.
Centres and widths are in input units (metres for the memory), weights in
output units.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Units(NamedTuple):
    """The units of a network, for drawing: K centres, widths and weights."""

    centres: np.ndarray  #: (K, N), in input units (metres for the memory)
    widths: np.ndarray  #: (K, N), σ_kj, same units as the centres
    weights: np.ndarray  #: (K,), α_k, in output units


class GaussianLayer:
    """Weights α (K,), centres μ (N, K) and widths σ (N, K) of the units."""

    def __init__(self, n_inputs: int) -> None:
        """An empty layer for inputs of dimension ``n_inputs``."""
        self.n_inputs = n_inputs
        self._ones = np.ones(n_inputs)
        self._set_theta(np.zeros((2 * n_inputs + 1, 0)))

    def _set_theta(self, theta: np.ndarray) -> None:
        n = self.n_inputs
        self.theta = theta  #: (2N+1, K): θ_k in column k
        self.alpha = theta[0]  #: (K,) view
        self.mu = theta[1 : n + 1]  #: (N, K) view
        self.sigma = theta[n + 1 :]  #: (N, K) view
        inv = 1.0 / self.sigma
        self._cache = np.concatenate([inv, -(inv * inv)])  # one array: one write per unit
        self.inv_sigma = self._cache[:n]  #: (N, K) cache of 1/σ
        self.neg_inv_sigma2 = self._cache[n:]  #: (N, K) cache of −1/σ²

    def _refresh(self, rows: slice | np.ndarray) -> None:
        """Recompute the caches of the units ``rows`` after their widths changed."""
        inv = 1.0 / self.sigma[:, rows]
        self.inv_sigma[:, rows] = inv
        self.neg_inv_sigma2[:, rows] = -(inv * inv)

    @property
    def n_units(self) -> int:
        """Number K of units."""
        return self.theta.shape[1]

    def units(self) -> Units:
        """Copies of centres and widths (K, N) and weights (K,)."""
        return Units(self.mu.T.copy(), self.sigma.T.copy(), self.alpha.copy())

    def variance_scales(self, rows: np.ndarray | slice, scaled: bool) -> np.ndarray:
        """Relative variance of each parameter of the units ``rows``: (2N+1, m).

        1 for every parameter (the paper's P0·I and Q·I), or with ``scaled``
        σ_kj² for unit k's centre and width in dimension j, i.e. centres and
        widths measured in units of the unit's own width.
        """
        widths = self.sigma[:, rows]
        if not scaled:
            return np.ones((2 * self.n_inputs + 1, widths.shape[1]))
        w2 = widths * widths
        return np.concatenate([np.ones((1, widths.shape[1])), w2, w2])

    def q_diagonal(self, i: int, q: float, scaled: bool) -> np.ndarray:
        """Q times :meth:`variance_scales` for the one unit ``i``: (2N+1,)."""
        if not scaled:
            return np.full(2 * self.n_inputs + 1, q)
        qw2 = [q * w * w for w in self.sigma[:, i].tolist()]
        return np.array([q, *qw2, *qw2])

    def output(self, x: np.ndarray) -> float:
        """Σ_k α_k φ_k(x) for one input x (N,); 0.0 without units."""
        if not self.theta.shape[1]:
            return 0.0
        z = x[:, None] - self.mu
        z *= z
        z *= self.neg_inv_sigma2
        q = self._ones @ z
        np.exp(q, out=q)
        return float(self.alpha @ q)

    def responses(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(‖x − μ_k‖² (K,), x − μ_k (N, K), φ (K,)) for one input x (N,)."""
        d = x[:, None] - self.mu
        sq = d * d
        dist2 = self._ones @ sq
        sq *= self.neg_inv_sigma2
        q = self._ones @ sq
        np.exp(q, out=q)
        return dist2, d, q

    def output_many(self, X: np.ndarray) -> np.ndarray:
        """Σ_k α_k φ_k at each row of X (n, N), in chunks of about 1M numbers."""
        out = np.zeros(X.shape[0])
        k = self.n_units
        if not k:
            return out
        chunk = max(1, 2**20 // (k * self.n_inputs))
        for start in range(0, X.shape[0], chunk):
            z = (X[start : start + chunk, :, None] - self.mu) * self.inv_sigma
            out[start : start + chunk] = np.exp(-np.einsum("ijk,ijk->ik", z, z)) @ self.alpha
        return out

    def gradient(self, i: int, d: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """∂(α_i φ_i)/∂θ_i at the sample with x − μ = ``d``: shape (2N+1,).

        Python floats: for one unit of a few dimensions this is faster than
        numpy's per-call overhead.
        """
        ph = float(phi[i])
        c = 2.0 * float(self.alpha[i]) * ph
        inv = self.inv_sigma[:, i].tolist()
        z = [dj * vj for dj, vj in zip(d[:, i].tolist(), inv, strict=True)]
        grad_mu = [c * zj * vj for zj, vj in zip(z, inv, strict=True)]
        grad_sigma = [gj * zj for gj, zj in zip(grad_mu, z, strict=True)]
        return np.array([ph, *grad_mu, *grad_sigma])

    def gradients(self, rows: np.ndarray | slice, d: np.ndarray, phi: np.ndarray) -> np.ndarray:
        """∂(α_k φ_k)/∂θ_k for the units ``rows`` (index array or slice): (2N+1, m)."""
        inv, phi_r = self.inv_sigma[:, rows], phi[rows]
        z = d[:, rows] * inv
        grad_mu = z * inv
        grad_mu *= 2.0 * self.alpha[rows] * phi_r
        return np.concatenate([phi_r[None], grad_mu, grad_mu * z])

    def add_to_unit(self, i: int, step: np.ndarray, min_width: float) -> None:
        """θ_i += step, then floor the widths at ``min_width`` (Python floats, as above)."""
        column = self.theta[:, i]
        column += step
        widths = column[self.n_inputs + 1 :].tolist()
        if min(widths) < min_width:
            widths = [max(w, min_width) for w in widths]
            column[self.n_inputs + 1 :] = widths
        inv = [1.0 / w for w in widths]
        self._cache[:, i] = inv + [-(v * v) for v in inv]

    def add_to_units(self, rows: np.ndarray, step: np.ndarray, min_width: float) -> None:
        """θ_k += step[:, column] for the units ``rows`` (an index array)."""
        n = self.n_inputs
        self.theta[:, rows] += step
        self.theta[n + 1 :, rows] = np.maximum(self.theta[n + 1 :, rows], min_width)
        self._refresh(rows)

    def add_to_all(self, step: np.ndarray, min_width: float) -> None:
        """θ += step for every unit, then floor the widths at ``min_width``."""
        self.theta += step
        np.maximum(self.sigma, min_width, out=self.sigma)
        inv, neg = self.inv_sigma, self.neg_inv_sigma2
        np.divide(1.0, self.sigma, out=inv)
        np.multiply(inv, inv, out=neg)
        np.negative(neg, out=neg)

    def extend(self, centres: np.ndarray, widths: np.ndarray, weights: np.ndarray) -> None:
        """Append units: centres and widths (m, N), weights (m,)."""
        new = np.concatenate([weights[None], centres.T, widths.T])
        self._set_theta(np.concatenate([self.theta, new], axis=1))

    def keep(self, mask: np.ndarray) -> None:
        """Keep only the units where ``mask`` is True."""
        self._set_theta(self.theta[:, mask])

    def copy(self) -> GaussianLayer:
        """An independent copy."""
        twin = GaussianLayer(self.n_inputs)
        twin._set_theta(self.theta.copy())
        return twin
