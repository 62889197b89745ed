"""Validation of the M-RAN hyper-parameters.

The constructor of :class:`app.learning.mran.MRAN` stores its arguments
verbatim; this module refuses values that would make the network meaningless
(a negative threshold, a non-positive width factor, an unknown EKF mode, …)
with an :class:`MRANError` that names the parameter and its valid range.

Parameters also arrive in imported documents, so each has an upper bound too: numbers
within ±1e100 (as inputs and targets, :data:`app.learning.input_checks.LIMIT`; an
integer as large as 10**400 is refused, not converted), and the counts that set the cost
of a learning step (the RMS ``window`` summed at each step, ``n_active`` units updated
per step, ``max_units``) within bounds that keep a step in the microseconds to
milliseconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from app.learning.errors import MRANError
from app.learning.input_checks import LIMIT

#: The EKF modes: the paper's full covariance, or per-unit blocks (EMRAN-like).
EKF_MODES = ("global", "local")


#: Upper bounds of the counts (each step sums the window, updates up to n_active units).
MAX_INPUTS = 1_000
MAX_WINDOW = 10_000
MAX_ACTIVE = 64
MAX_UNITS_BOUND = 1_000_000
MAX_PRUNE_WINDOW = 10**9
#: Least ``min_width`` [input units]: 1/σ² stays finite (σ below about 1e-154 makes it
#: infinite, and φ NaN at the unit's centre), with a margin; the default is 1e-6.
MIN_WIDTH_FLOOR = 1e-12


def _is_number(value: Any) -> bool:
    """A bool-free int or float, finite and within ±LIMIT (ints compared exactly: never
    converted, so 10**400 cannot overflow)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    if isinstance(value, float) and not math.isfinite(value):
        return False
    return abs(value) <= LIMIT


def _is_count(value: Any, lowest: int = 0, highest: int = MAX_UNITS_BOUND) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and lowest <= value <= highest


_Check = tuple[Callable[[Any], bool], str]

#: parameter -> (test, description of the valid values)
_CHECKS: dict[str, _Check] = {
    "n_inputs": (lambda v: _is_count(v, 1, MAX_INPUTS), f"an integer >= 1 and <= {MAX_INPUTS}"),
    "epsilon": (lambda v: _is_number(v) and v >= 0, f"a finite number >= 0 and <= {LIMIT:g}"),
    "e_min": (lambda v: _is_number(v) and v >= 0, f"a finite number >= 0 and <= {LIMIT:g}"),
    "e_rms_min": (lambda v: _is_number(v) and v >= 0, f"a finite number >= 0 and <= {LIMIT:g}"),
    "q": (lambda v: _is_number(v) and v >= 0, f"a finite number >= 0 and <= {LIMIT:g}"),
    "kappa": (lambda v: _is_number(v) and v > 0, f"a finite number > 0 and <= {LIMIT:g}"),
    "ekf": (lambda v: v in EKF_MODES, f"one of {list(EKF_MODES)}"),
    "window": (lambda v: _is_count(v, 1, MAX_WINDOW), f"an integer >= 1 and <= {MAX_WINDOW}"),
    "first_width": (
        lambda v: v is None or (_is_number(v) and v > 0),
        f"None or a number > 0 and <= {LIMIT:g}",
    ),
    "r": (lambda v: _is_number(v) and v > 0, f"a finite number > 0 and <= {LIMIT:g}"),
    "p0": (lambda v: _is_number(v) and v > 0, f"a finite number > 0 and <= {LIMIT:g}"),
    "epsilon_min": (lambda v: _is_number(v) and v >= 0, f"a finite number >= 0 and <= {LIMIT:g}"),
    "epsilon_decay": (lambda v: _is_number(v) and 0 < v <= 1, "a number in (0, 1]"),
    "width_scaled": (lambda v: isinstance(v, bool), "True or False"),
    "learn_bias": (lambda v: isinstance(v, bool), "True or False"),
    "bias": (_is_number, f"a number within ±{LIMIT:g}"),
    "prune": (lambda v: isinstance(v, bool), "True or False"),
    "prune_threshold": (lambda v: _is_number(v) and 0 <= v < 1, "a number in [0, 1)"),
    "prune_window": (
        lambda v: _is_count(v, 1, MAX_PRUNE_WINDOW),
        f"an integer >= 1 and <= {MAX_PRUNE_WINDOW}",
    ),
    "max_units": (
        lambda v: v is None or _is_count(v, 0, MAX_UNITS_BOUND),
        f"None or an integer >= 0 and <= {MAX_UNITS_BOUND}",
    ),
    "min_width": (
        lambda v: _is_number(v) and v >= MIN_WIDTH_FLOOR,
        f"a finite number >= {MIN_WIDTH_FLOOR:g} and <= {LIMIT:g}",
    ),
    "n_active": (lambda v: _is_count(v, 1, MAX_ACTIVE), f"an integer >= 1 and <= {MAX_ACTIVE}"),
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
