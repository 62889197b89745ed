"""Simulated operators for the study: hidden preferences, a tolerance, noisy hands.

Each operator has a :class:`~app.experiments.preference_field.PreferenceField` per tool
(the tool sets the typical view: an overview for the vibrometer, a close look for the
gripper; the operator adds a personal bias, tilt and bumps). On arrival they look at the
picture and do nothing while the distance is within their ``tolerance`` of what they
prefer. Otherwise they correct (:class:`~app.experiments.zoom_correction.ZoomHand`)
toward their preference as they judge it this time (``aim_noise``), with a shaky stick
(``axis_noise``), until within a third of their tolerance.

With a viewpoint preference (the study's ``--viewpoint``) they also want the camera at
angles [rad] from the nominal view, a field per tool and angle
(:func:`view_preference_fields`), and correct each angle the same way (the viewpoint axes,
one angle at a time) when it is off by more than ``view_tolerance``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from app.experiments.preference_field import PreferenceField
from app.experiments.zoom_correction import HandParameters, ZoomHand

#: Typical preferred offset [m] per tool, from the 1.0 m nominal zoom.
TOOL_BASE: dict[str, float] = {"laser_vibrometer": 0.25, "gripper": -0.3, "inspection_probe": -0.1}
#: Typical preferred viewpoint (azimuth, elevation) [rad] per tool, from the nominal view:
#: the vibrometer's beam seen from the side, the gripper's fingers from above.
TOOL_VIEW_BASE: dict[str, tuple[float, float]] = {
    "laser_vibrometer": (0.35, 0.0),
    "gripper": (-0.2, 0.2),
    "inspection_probe": (0.1, -0.1),
}


@dataclass(frozen=True)
class SimulatedOperator:
    """One operator; lengths in metres."""

    name: str
    preferences: Mapping[str, PreferenceField]  # tool name -> preferred offset field
    tolerance: float  # [m] no correction while the error is smaller
    aim_noise: float = 0.01  # [m] std of where they aim in one correction
    axis_noise: float = 0.05  # std of the joystick deflection, per tick
    # tool name -> (azimuth, elevation) preferred offset fields [rad]; None: no viewpoint wish
    view_preferences: Mapping[str, tuple[PreferenceField, PreferenceField]] | None = None
    view_tolerance: float = 0.1  # [rad] no viewpoint correction while the error is smaller
    view_aim_noise: float = 0.01  # [rad] std of where they aim in one viewpoint correction

    def preferred_viewpoint(self, tool: str, p: np.ndarray) -> tuple[float, float]:
        """The (azimuth, elevation) offsets [rad] this operator wants at ``p`` with ``tool``."""
        if self.view_preferences is None:
            return 0.0, 0.0  # no viewpoint wish: the nominal view
        azimuth, elevation = self.view_preferences[tool]
        return azimuth(p), elevation(p)

    def start_view_correction(self, preferred: float, dt: float, rng: np.random.Generator) -> ZoomHand:
        """A correction episode of one viewpoint angle toward ``preferred`` [rad]."""
        aim = preferred + rng.normal(0.0, self.view_aim_noise)
        return ZoomHand(aim, dt, HandParameters(satisfied=self.view_tolerance / 3))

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


def view_preference_fields(
    tools: Sequence[str],
    volume_min: np.ndarray,
    volume_max: np.ndarray,
    rng: np.random.Generator,
    limits: tuple[float, float],
) -> dict[str, tuple[PreferenceField, PreferenceField]]:
    """Random (azimuth, elevation) preference fields [rad] per tool for one operator, each
    held 0.05 rad inside the commanded limits ``limits`` [rad]."""
    bias = rng.normal(0.0, 0.1, 2)  # [rad] this operator likes the camera a bit round
    fields = {}
    for tool in tools:
        base = np.asarray(TOOL_VIEW_BASE.get(tool, (0.0, 0.0))) + bias
        pair = []
        for axis in range(2):
            span = limits[axis] - 0.05
            field = PreferenceField.random(
                rng, volume_min, volume_max, float(base[axis]), tilt=0.5 * span, bump_height=0.5 * span
            )
            pair.append(replace(field, low=-span, high=span))
        fields[tool] = (pair[0], pair[1])
    return fields


def with_viewpoints(
    operators: Sequence[SimulatedOperator],
    tools: Sequence[str],
    volume_min: np.ndarray,
    volume_max: np.ndarray,
    rng: np.random.Generator,
    limits: tuple[float, float],
    tolerance: tuple[float, float] = (0.06, 0.12),
) -> list[SimulatedOperator]:
    """The same operators who also want a viewpoint per place (tolerance 3.4-6.9°), drawn from
    ``rng`` alone so that their zoom preferences stay as they were."""
    return [
        replace(
            o,
            view_preferences=view_preference_fields(tools, volume_min, volume_max, rng, limits),
            view_tolerance=float(rng.uniform(*tolerance)),
        )
        for o in operators
    ]
