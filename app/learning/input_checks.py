"""Refusal of bad inputs to the learners: dimension, type, NaN, infinity, range.

Every check raises :class:`MRANError` with the expected form in the message
and returns the value in the form the learners compute with. They run before
any learned state is touched, so a refused call changes nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from app.learning.errors import MRANError

#: Largest magnitude accepted for an input, target or error: squares of larger
#: values overflow to infinity (distances, the RMS window of (9)).
LIMIT = 1e100


def as_input(x: Sequence[float] | np.ndarray, n_inputs: int) -> np.ndarray:
    """x as a float array of shape (n_inputs,) with finite entries."""
    try:
        xa = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise MRANError(f"x must be a sequence of {n_inputs} numbers, got {x!r}") from None
    if xa.shape != (n_inputs,):
        raise MRANError(f"x must have {n_inputs} values, got shape {xa.shape}")
    # Python over a short list is cheaper than numpy's reductions for N = 3.
    values = xa.tolist()
    if not all(map(math.isfinite, values)):
        raise MRANError(f"x holds NaN or infinity: {values}")
    if max(map(abs, values), default=0.0) > LIMIT:
        raise MRANError(f"x is out of range (|x_j| <= {LIMIT:g}): {values}")
    return xa


def as_batch(X: Sequence[Sequence[float]] | np.ndarray, n_inputs: int) -> np.ndarray:
    """X as a float array of shape (n, n_inputs) with finite entries."""
    try:
        Xa = np.asarray(X, dtype=np.float64)
    except (TypeError, ValueError):
        raise MRANError(f"X must be an (n, {n_inputs}) array of numbers") from None
    if Xa.ndim != 2 or Xa.shape[1] != n_inputs:
        raise MRANError(f"X must have shape (n, {n_inputs}), got {Xa.shape}")
    if not np.isfinite(Xa).all():
        raise MRANError("X holds NaN or infinity")
    if Xa.size and np.abs(Xa).max() > LIMIT:
        raise MRANError(f"X is out of range (|x| <= {LIMIT:g})")
    return Xa


def as_finite_number(value: float, name: str) -> float:
    """value as a finite float (strings, None, NaN and infinity are refused)."""
    if isinstance(value, (str, bytes)):
        raise MRANError(f"{name} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise MRANError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise MRANError(f"{name} must be finite, got {number}")
    if abs(number) > LIMIT:
        raise MRANError(f"{name} is out of range (|{name}| <= {LIMIT:g}): {number}")
    return number
