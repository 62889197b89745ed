"""Packing of symmetric matrices into their upper triangles, for saved states.

A symmetric n×n matrix is stored as its n(n+1)/2 upper-triangle entries in
row-major order (``numpy.triu_indices``). This halves the size of a saved
covariance and makes the loaded matrix symmetric by construction.
"""

from __future__ import annotations

import numpy as np


def packed_size(n: int) -> int:
    """Number of entries of the packed upper triangle of an n×n matrix."""
    return n * (n + 1) // 2


def pack(matrices: np.ndarray) -> np.ndarray:
    """Upper triangles of a matrix (n, n) or a stack of matrices (..., n, n)."""
    n = matrices.shape[-1]
    rows, cols = np.triu_indices(n)
    return matrices[..., rows, cols]


def unpack(packed: np.ndarray, n: int) -> np.ndarray:
    """Symmetric matrices from packed upper triangles (..., n(n+1)/2) -> (..., n, n)."""
    rows, cols = np.triu_indices(n)
    out = np.zeros((*packed.shape[:-1], n, n))
    out[..., rows, cols] = packed
    out[..., cols, rows] = packed
    return out
