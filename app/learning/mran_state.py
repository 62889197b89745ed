"""The saved state of an M-RAN network: format, version and validation.

A state is a JSON-safe dict::

    {"format": "mran", "version": 1,
     "params": {<every constructor argument>},
     "state": {"n_seen": int, "bias": float,
               "weights": [K], "centres": [K][N], "widths": [K][N],
               "idle": [K] (consecutive idle samples, for pruning),
               "squared_errors": [≤ M] (the RMS window of (9), oldest first),
               "covariance": {...}}}

The covariance is ``{"packed": [...]}``, the upper triangle of P, in global
mode, and ``{"blocks": [K][(2N+1)(2N+2)/2], "bias_variance": float | null}`` in
local mode. Floats are written with Python's shortest round-trip repr, so a
state survives ``json.dumps``/``json.loads`` bit for bit. Decoding refuses an
unknown format or version, missing or unknown fields, wrong shapes, NaN or
infinity, and widths below the network's ``min_width`` (a width the network itself never
holds: growth and every EKF step floor the widths there; a narrower one makes φ NaN at the
unit's centre and its corrections do nothing), always with an :class:`MRANError`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from app.learning.errors import MRANError
from app.learning.mran_params import PARAM_NAMES, check_params
from app.learning.state_fields import (
    as_count,
    as_finite_array,
    require_keys,
    require_mapping,
)

STATE_FORMAT = "mran"
#: Version written by this library; the only one it reads.
STATE_VERSION = 1

_TOP_FIELDS = ("format", "version", "params", "state")
_LEARNED_FIELDS = (
    "n_seen",
    "bias",
    "weights",
    "centres",
    "widths",
    "idle",
    "squared_errors",
    "covariance",
)


def encode_state(params: dict[str, Any], learned: dict[str, Any]) -> dict[str, Any]:
    """Wrap hyper-parameters and learned state with the format and version."""
    return {
        "format": STATE_FORMAT,
        "version": STATE_VERSION,
        "params": dict(params),
        "state": learned,
    }


def _unit_matrix(fields: Mapping, key: str, k: int, n: int) -> np.ndarray:
    value = fields.get(key)
    if k == 0 and isinstance(value, (list, tuple, np.ndarray)) and np.size(value) == 0:
        return np.zeros((0, n))
    return as_finite_array(fields, key, (k, n))


def check_units(
    centres: Any, widths: Any, weights: Any, n_inputs: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validated unit arrays: centres and widths (K, N), weights (K,), widths > 0."""
    fields = {"centres": centres, "widths": widths, "weights": weights}
    if isinstance(weights, (str, bytes)) or np.ndim(weights) != 1:
        raise MRANError(f"'weights' must be a flat list of numbers, got shape {np.shape(weights)}")
    k = len(weights)
    weights = as_finite_array(fields, "weights", (k,))
    centres = _unit_matrix(fields, "centres", k, n_inputs)
    widths = _unit_matrix(fields, "widths", k, n_inputs)
    if np.any(widths <= 0.0):
        raise MRANError("'widths' holds a non-positive width")
    return centres, widths, weights


def _check_min_width(widths: np.ndarray, min_width: float) -> None:
    """Refuse a width below ``min_width`` [input units], naming the first such unit."""
    narrow = np.argwhere(widths < min_width)
    if narrow.size:
        unit, dim = (int(i) for i in narrow[0])
        raise MRANError(
            f"state field 'widths' holds {widths[unit, dim]!r} (unit {unit}, input {dim}), "
            f"below min_width={min_width!r}: every width must be >= min_width"
        )


def decode_state(state: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """Validate a saved state; returns (hyper-parameters, learned arrays).

    The learned dict holds numpy arrays ``weights`` (K,), ``centres`` and
    ``widths`` (K, N), ``idle`` (K,) ints, the list ``squared_errors``, floats
    ``bias``, int ``n_seen`` and the raw ``covariance`` mapping (checked by
    the EKF that loads it).
    """
    state = require_mapping(state, "state")
    require_keys(state, _TOP_FIELDS, "state")
    if state["format"] != STATE_FORMAT:
        raise MRANError(f"state format {state['format']!r} is not {STATE_FORMAT!r}")
    if state["version"] != STATE_VERSION:
        raise MRANError(f"unknown state version {state['version']!r}; this library reads {STATE_VERSION}")
    params = dict(require_mapping(state["params"], "state params"))
    require_keys(params, PARAM_NAMES, "state params")
    check_params(params)
    learned = require_mapping(state["state"], "learned state")
    require_keys(learned, _LEARNED_FIELDS, "learned state")
    centres, widths, weights = check_units(
        learned["centres"], learned["widths"], learned["weights"], params["n_inputs"]
    )
    _check_min_width(widths, params["min_width"])
    k = weights.shape[0]
    out: dict[str, Any] = {
        "weights": weights,
        "centres": centres,
        "widths": widths,
        "bias": float(as_finite_array(learned, "bias", ())),
        "n_seen": as_count(learned, "n_seen"),
        "covariance": require_mapping(learned["covariance"], "covariance"),
    }
    idle = as_finite_array(learned, "idle", (k,))
    if np.any(idle < 0) or np.any(idle != np.round(idle)):
        raise MRANError("state field 'idle' must hold non-negative integers")
    out["idle"] = idle.astype(np.int64)
    errors = learned["squared_errors"]
    if not isinstance(errors, (list, tuple)) or len(errors) > params["window"]:
        raise MRANError(f"state field 'squared_errors' must be a list of <= {params['window']}")
    errors = as_finite_array(learned, "squared_errors", (len(errors),))
    if np.any(errors < 0.0):
        raise MRANError("state field 'squared_errors' holds a negative value")
    out["squared_errors"] = errors.tolist()
    if not params["learn_bias"] and out["bias"] != params["bias"]:
        raise MRANError("state field 'bias' differs from the fixed bias of params")
    return params, out
