"""Named M-RAN parameter sets for the service (``LCP_MRAN_PRESET``).

``paper`` is Table 1 of the paper with the class's documented defaults for the rest.
"""

from __future__ import annotations

from typing import Any

from app.learning.errors import MRANError

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
}


def preset_parameters(name: str) -> dict[str, Any]:
    """The parameters of preset ``name`` (a copy); refuses an unknown name."""
    try:
        return dict(PRESETS[name])
    except KeyError:
        raise MRANError(f"unknown M-RAN preset {name!r}; available: {sorted(PRESETS)}") from None
