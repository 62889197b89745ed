"""Validation of the M-RAN hyper-parameters.

The constructor of :class:`app.learning.mran.MRAN` stores its arguments
verbatim; this module refuses values that would make the network meaningless
(a negative threshold, a non-positive width factor, an unknown EKF mode, …)
with an :class:`MRANError` that names the parameter and its valid range.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from app.learning.errors import MRANError

#: The EKF modes: the paper's full covariance, or per-unit blocks (EMRAN-like).
EKF_MODES = ("global", "local")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _is_count(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


_Check = tuple[Callable[[Any], bool], str]

#: parameter -> (test, description of the valid values)
_CHECKS: dict[str, _Check] = {
    "n_inputs": (lambda v: _is_count(v) and v >= 1, "an integer >= 1"),
    "epsilon": (lambda v: _is_number(v) and v >= 0, "a finite number >= 0"),
    "e_min": (lambda v: _is_number(v) and v >= 0, "a finite number >= 0"),
    "e_rms_min": (lambda v: _is_number(v) and v >= 0, "a finite number >= 0"),
    "q": (lambda v: _is_number(v) and v >= 0, "a finite number >= 0"),
    "kappa": (lambda v: _is_number(v) and v > 0, "a finite number > 0"),
    "ekf": (lambda v: v in EKF_MODES, f"one of {list(EKF_MODES)}"),
    "window": (lambda v: _is_count(v) and v >= 1, "an integer >= 1"),
    "first_width": (lambda v: v is None or (_is_number(v) and v > 0), "None or a number > 0"),
    "r": (lambda v: _is_number(v) and v > 0, "a finite number > 0"),
    "p0": (lambda v: _is_number(v) and v > 0, "a finite number > 0"),
    "epsilon_min": (lambda v: _is_number(v) and v >= 0, "a finite number >= 0"),
    "epsilon_decay": (lambda v: _is_number(v) and 0 < v <= 1, "a number in (0, 1]"),
    "width_scaled": (lambda v: isinstance(v, bool), "True or False"),
    "learn_bias": (lambda v: isinstance(v, bool), "True or False"),
    "bias": (_is_number, "a finite number"),
    "prune": (lambda v: isinstance(v, bool), "True or False"),
    "prune_threshold": (lambda v: _is_number(v) and 0 <= v < 1, "a number in [0, 1)"),
    "prune_window": (lambda v: _is_count(v) and v >= 1, "an integer >= 1"),
    "max_units": (lambda v: v is None or (_is_count(v) and v >= 0), "None or an integer >= 0"),
    "min_width": (lambda v: _is_number(v) and v > 0, "a finite number > 0"),
    "n_active": (lambda v: _is_count(v) and v >= 1, "an integer >= 1"),
    "active_response": (lambda v: _is_number(v) and 0 <= v <= 1, "a number in [0, 1]"),
}

#: Names of all hyper-parameters, in constructor order.
PARAM_NAMES: tuple[str, ...] = tuple(_CHECKS)


def check_params(params: Mapping[str, Any]) -> None:
    """Refuse any hyper-parameter outside its valid range (all names must be known)."""
    unknown = sorted(set(params) - set(_CHECKS))
    if unknown:
        raise MRANError(f"unknown M-RAN parameter(s) {unknown}; valid: {list(PARAM_NAMES)}")
    for name, value in params.items():
        test, valid = _CHECKS[name]
        if not test(value):
            raise MRANError(f"M-RAN parameter {name}={value!r} is invalid: expected {valid}")
