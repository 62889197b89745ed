"""Validated reading of the fields of a saved network state.

A saved state comes from JSON, a database or another process, so every field
is checked for presence, type, shape and finiteness before it is used. Every
refusal is an :class:`MRANError` that names the field.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from app.learning.errors import MRANError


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
    except (TypeError, ValueError) as exc:
        raise MRANError(f"state field {key!r} is not numeric or ragged: {exc}") from None
    if array.shape != shape:
        raise MRANError(f"state field {key!r} has shape {array.shape}, expected {shape}")
    if not np.isfinite(array).all():
        raise MRANError(f"state field {key!r} holds NaN or infinity")
    return array


def as_count(state: Mapping, key: str) -> int:
    """``state[key]`` as a non-negative int (JSON integer)."""
    if key not in state:
        raise MRANError(f"state field {key!r} is missing")
    value = state[key]
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise MRANError(f"state field {key!r} must be a non-negative integer, got {value!r}")
    return int(value)
