"""Validated reading of the fields of a saved network state.

A saved state comes from JSON, a database or another process, so every field
is checked for presence, type, shape, finiteness and range (±1e100, as the learners'
inputs) before it is used. Every
refusal is an :class:`MRANError` that names the field.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from app.learning.errors import MRANError
from app.learning.input_checks import LIMIT

MAX_COUNT = 2**63 - 1  # largest count in a state (a sample counter: never reached)


def require_mapping(value: Any, name: str) -> Mapping:
    """``value`` itself, if it is a mapping (a JSON object)."""
    if not isinstance(value, Mapping):
        raise MRANError(f"{name} must be a mapping, got {type(value).__name__}")
    return value


def require_keys(state: Mapping, keys: Iterable[str], name: str) -> None:
    """Refuse a mapping that lacks one of ``keys`` or has others."""
    expected = set(keys)
    missing = sorted(expected - set(state))
    unknown = sorted(set(state) - expected)
    if missing:
        raise MRANError(f"{name} is missing field(s) {missing}")
    if unknown:
        raise MRANError(f"{name} has unknown field(s) {unknown}; expected {sorted(expected)}")


def as_finite_array(state: Mapping, key: str, shape: tuple[int, ...]) -> np.ndarray:
    """``state[key]`` as a float array of exactly ``shape`` with only finite entries."""
    if key not in state:
        raise MRANError(f"state field {key!r} is missing")
    value = state[key]
    if isinstance(value, (str, bytes, bool)):
        raise MRANError(f"state field {key!r} is not numeric")
    try:
        array = np.asarray(value, dtype=float)
    except OverflowError:  # an integer such as 10**400
        raise MRANError(f"state field {key!r} holds a number out of range (|v| <= {LIMIT:g})") from None
    except (TypeError, ValueError) as exc:
        raise MRANError(f"state field {key!r} is not numeric or ragged: {exc}") from None
    if array.shape != shape:
        raise MRANError(f"state field {key!r} has shape {array.shape}, expected {shape}")
    if not np.isfinite(array).all():
        raise MRANError(f"state field {key!r} holds NaN or infinity")
    if array.size and np.abs(array).max() > LIMIT:
        raise MRANError(f"state field {key!r} holds a number out of range (|v| <= {LIMIT:g})")
    return array


def as_count(state: Mapping, key: str) -> int:
    """``state[key]`` as a non-negative int (JSON integer)."""
    if key not in state:
        raise MRANError(f"state field {key!r} is missing")
    value = state[key]
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 0 <= value <= MAX_COUNT:
        raise MRANError(f"state field {key!r} must be an integer in [0, 2**63), got {value!r:.40}")
    return int(value)


COVARIANCE_TOLERANCE = 1e-9  # relative to the largest variance: round-off, not a defect


def require_covariance(matrices: np.ndarray, name: str) -> None:
    """Refuse a covariance (d, d), or a stack of them (K, d, d), that is not positive
    semi-definite: the EKF's innovation variance R + aᵀPa could then be zero or negative.
    A learnt covariance is one up to round-off (each step subtracts u uᵀ with
    u = P a / sqrt(R + aᵀPa) and adds Q), so a jitter of :data:`COVARIANCE_TOLERANCE`
    times the largest variance is allowed. One Cholesky factorisation per matrix."""
    if matrices.size == 0:
        return
    stack = matrices.reshape((-1, *matrices.shape[-2:]))
    diagonals = np.diagonal(stack, axis1=1, axis2=2)
    if np.any(diagonals < 0.0):
        raise MRANError(f"{name}: a variance on a diagonal is negative")
    jitter = COVARIANCE_TOLERANCE * np.maximum(diagonals.max(axis=1), np.finfo(float).tiny)
    eye = np.eye(stack.shape[-1])
    try:
        np.linalg.cholesky(stack + jitter[:, None, None] * eye)
    except np.linalg.LinAlgError:
        raise MRANError(f"{name} is not positive semi-definite (not a covariance)") from None
