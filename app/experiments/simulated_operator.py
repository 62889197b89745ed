"""Simulated operators for the study: hidden preferences, a tolerance, noisy hands.

Each operator has a :class:`~app.experiments.preference_field.PreferenceField` per tool
(the tool sets the typical view: an overview for the vibrometer, a close look for the
gripper; the operator adds a personal bias, tilt and bumps). On arrival they look at the
picture and do nothing while the distance is within their ``tolerance`` of what they
prefer. Otherwise they correct (:class:`~app.experiments.zoom_correction.ZoomHand`)
toward their preference as they judge it this time (``aim_noise``), with a shaky stick
(``axis_noise``), until within a third of their tolerance.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from app.experiments.preference_field import PreferenceField
from app.experiments.zoom_correction import HandParameters, ZoomHand

#: Typical preferred offset [m] per tool, from the 1.0 m nominal zoom.
TOOL_BASE: dict[str, float] = {"laser_vibrometer": 0.25, "gripper": -0.3, "inspection_probe": -0.1}


@dataclass(frozen=True)
class SimulatedOperator:
    """One operator; lengths in metres."""

    name: str
    preferences: Mapping[str, PreferenceField]  # tool name -> preferred offset field
    tolerance: float  # [m] no correction while the error is smaller
    aim_noise: float = 0.01  # [m] std of where they aim in one correction
    axis_noise: float = 0.05  # std of the joystick deflection, per tick

    def preferred_offset(self, tool: str, p: np.ndarray) -> float:
        """What this operator wants at ``p`` with ``tool``: an offset [m] from nominal."""
        return self.preferences[tool](p)

    def start_correction(self, preferred_distance: float, dt: float, rng: np.random.Generator) -> ZoomHand:
        """A correction episode toward the preferred distance [m] as judged this time."""
        aim = preferred_distance + rng.normal(0.0, self.aim_noise)
        hand = HandParameters(satisfied=self.tolerance / 3)
        return ZoomHand(aim, dt, hand)

    def shake(self, axis: float, rng: np.random.Generator) -> float:
        """The deflection actually given for an intended one (no shake at rest)."""
        if axis == 0.0:
            return 0.0
        return float(np.clip(axis + rng.normal(0.0, self.axis_noise), -1.0, 1.0))


def make_operators(
    count: int,
    tools: Sequence[str],
    volume_min: np.ndarray,
    volume_max: np.ndarray,
    rng: np.random.Generator,
    tolerance: tuple[float, float] = (0.03, 0.06),
) -> list[SimulatedOperator]:
    """``count`` operators with random preference fields and tolerances [m]."""
    operators = []
    for i in range(count):
        bias = rng.normal(0.0, 0.1)  # [m] this operator likes a bit closer or farther
        fields = {
            tool: PreferenceField.random(rng, volume_min, volume_max, TOOL_BASE.get(tool, 0.0) + bias)
            for tool in tools
        }
        operators.append(SimulatedOperator(f"operator-{i + 1}", fields, rng.uniform(*tolerance)))
    return operators
