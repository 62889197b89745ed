"""Named M-RAN parameter sets for the service (``LCP_MRAN_PRESET``).

- ``paper``: Table 1 of the paper with the class's documented defaults for the rest.
- ``product``: Table 1 with wider units and a shorter novelty distance, chosen from
  ``learning-camera experiment operators`` (see ``docs/experiments.md``):

  - ``epsilon`` 0.4 → 0.1 m: Table 1's 0.4 m novelty distance is wider than the spacing
    of the places an operator works at on a process structure. A correction between
    about 5 cm and 0.4 m from a taught place can neither grow a unit (7) nor move the
    narrow unit there (φ ≈ 0 at the sample), so the memory would ignore the operator.
  - ``kappa`` 0.1 → 0.4 and ``first_width`` 0.2 m (κ·ε = 0.04 m before): a taught
    preference carries over a useful neighbourhood (the unit's width is 0.4 × the
    distance to the nearest taught place, 0.2 m for the first), so coming back a little
    off a taught place still retrieves it, while places 0.5 m apart do not mix.

  What the study measured with each preset is in docs/experiments.md, section 3
  ("Product defaults from this evidence").
"""

from __future__ import annotations

from typing import Any

from app.learning.errors import MRANError

PRESETS: dict[str, dict[str, Any]] = {
    "paper": {},
    "product": {"epsilon": 0.1, "kappa": 0.4, "first_width": 0.2},
}


def preset_parameters(name: str) -> dict[str, Any]:
    """The parameters of preset ``name`` (a copy); refuses an unknown name."""
    try:
        return dict(PRESETS[name])
    except KeyError:
        raise MRANError(f"unknown M-RAN preset {name!r}; available: {sorted(PRESETS)}") from None
