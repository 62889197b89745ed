"""The validation of an imported network state: a memory's or a population's.

Validated whole before anything changes (finite numbers, the state itself, the
hyper-parameters within their bounds, at most ``LCP_MAX_MEMORY_UNITS`` units per network,
fewer with the global EKF); a bad document is a 422 that says what is wrong.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from fastapi import HTTPException

from app.learning import MRANError
from app.learning.preference_memory import GLOBAL_EKF_MAX_UNITS, unit_bound
from app.learning.preference_networks import PreferenceNetworks


def first_non_finite(value: Any, where: str = "network") -> str | None:
    """The path of the first NaN or infinite number in a JSON value (None: there is none)."""
    if isinstance(value, float) and not math.isfinite(value):
        return where
    if isinstance(value, dict):
        items: Iterable[tuple[object, object]] = value.items()
    elif isinstance(value, list):
        items = enumerate(value)
    else:
        return None
    for key, item in items:
        found = first_non_finite(item, f"{where}.{key}")
        if found:
            return found
    return None


def validated_networks(
    network: dict[str, Any], parameters: dict[str, Any], max_units: int
) -> PreferenceNetworks:
    """The networks of an imported ``network`` state, each bounded as a memory holds it.

    Raises:
        HTTPException: 422, with what is wrong.
    """
    bad = first_non_finite(network) or first_non_finite(parameters, "parameters")
    if bad:
        raise HTTPException(422, f"{bad} is not a finite number")
    try:
        networks = PreferenceNetworks.from_state(network)
    except MRANError as error:
        raise HTTPException(422, f"invalid network: {error}") from None
    if networks.n_inputs != 3:
        raise HTTPException(422, f"the network takes {networks.n_inputs} inputs; memories take 3")
    for net in networks.all_networks():
        most = unit_bound(net, max_units)
        if most is not None and net.n_units > most:
            raise HTTPException(
                422,
                f"a network has {net.n_units} units; a memory holds at "
                f"most {most} (LCP_MAX_MEMORY_UNITS; {GLOBAL_EKF_MAX_UNITS} "
                "with the global EKF)",
            )
        net.max_units = most  # as the memory will hold it: it never grows past the cap
    return networks
