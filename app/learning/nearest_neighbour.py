"""A plain nearest-neighbour table: the memory that stores every sample.

predict_one(x) returns the target of the stored sample nearest to x
(Euclidean); learn_one(x, y) stores the sample. The baseline beside M-RAN in
``learning-camera bench mran``: as accurate as its data is dense, with memory
and query time growing with every sample.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.learning.input_checks import as_finite_number, as_input


class NearestNeighbourTable:
    """Stores all samples; answers with the nearest one's target (0 when empty)."""

    def __init__(self, n_inputs: int) -> None:
        """An empty table for inputs of dimension ``n_inputs``."""
        self.n_inputs = n_inputs
        self._X = np.zeros((16, n_inputs))
        self._y = np.zeros(16)
        self._n = 0

    @property
    def n_samples(self) -> int:
        """Number of stored samples."""
        return self._n

    def learn_one(self, x: Sequence[float] | np.ndarray, y: float) -> None:
        """Store the sample (x, y)."""
        xa, ya = as_input(x, self.n_inputs), as_finite_number(y, "y")
        if self._n == self._X.shape[0]:
            self._X = np.concatenate([self._X, np.zeros_like(self._X)])
            self._y = np.concatenate([self._y, np.zeros_like(self._y)])
        self._X[self._n] = xa
        self._y[self._n] = ya
        self._n += 1

    def predict_one(self, x: Sequence[float] | np.ndarray) -> float:
        """Target of the nearest stored sample."""
        xa = as_input(x, self.n_inputs)
        if not self._n:
            return 0.0
        d = self._X[: self._n] - xa
        return float(self._y[np.argmin(np.einsum("ij,ij->i", d, d))])

    def samples(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the stored inputs (n, N) and targets (n,)."""
        return self._X[: self._n].copy(), self._y[: self._n].copy()
