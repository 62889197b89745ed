"""The per-tick record of a course run: what the operator did and what the camera did."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.loop.learning_camera import TickReport

PHASES = ("move", "pause", "correct", "settle")


@dataclass
class TimeSeries:
    """Columns of one run, one entry per control tick (lengths in metres, angles in radians)."""

    dt: float  # [s] control period
    transition: list[int] = field(default_factory=list)
    phase: list[str] = field(default_factory=list)  # one of PHASES
    tool_position: list[np.ndarray] = field(default_factory=list)  # [m]
    zoom_distance: list[float] = field(default_factory=list)  # [m] measured camera to target
    commanded: list[float] = field(default_factory=list)  # [m] zoomDist given to the camera
    learned_offset: list[float] = field(default_factory=list)  # [m] memory output
    joystick_zoom: list[float] = field(default_factory=list)  # j ∈ [−1, 1]
    trained: list[bool] = field(default_factory=list)
    fr_q: list[np.ndarray] = field(default_factory=list)  # [rad] measured at the tick's start

    def append(self, transition: int, phase: str, joystick_zoom: float, report: TickReport) -> None:
        """Record one tick."""
        self.transition.append(transition)
        self.phase.append(phase)
        self.tool_position.append(report.cell.tool_position)
        self.zoom_distance.append(report.cell.zoom_distance)
        self.commanded.append(report.commanded)
        self.learned_offset.append(report.learned_offset)
        self.joystick_zoom.append(joystick_zoom)
        self.trained.append(report.trained)
        self.fr_q.append(report.cell.fr_q)

    def __len__(self) -> int:
        return len(self.phase)

    @property
    def time(self) -> np.ndarray:
        """Simulated time of each tick [s]."""
        return np.arange(len(self)) * self.dt

    def indices(self, transition: int) -> np.ndarray:
        """The ticks of one transition."""
        return np.flatnonzero(np.asarray(self.transition) == transition)

    def to_json(self, digits: int = 6) -> dict[str, Any]:
        """JSON-safe columns, floats rounded to ``digits`` decimals (µm, µrad at 6)."""

        def rounded(values: Any) -> Any:
            return np.round(np.asarray(values, dtype=float), digits).tolist()

        return {
            "dt_s": self.dt,
            "time_s": rounded(self.time),
            "transition": list(self.transition),
            "phase": list(self.phase),
            "tool_position_m": rounded(self.tool_position),
            "zoom_distance_m": rounded(self.zoom_distance),
            "commanded_zoom_m": rounded(self.commanded),
            "learned_offset_m": rounded(self.learned_offset),
            "joystick_zoom": rounded(self.joystick_zoom),
            "trained": [bool(t) for t in self.trained],
            "fr_q_rad": rounded(self.fr_q),
        }
