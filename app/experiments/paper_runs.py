"""The paper's section 5 experiment as data: the case it studies, the paper's own tables,
and what one run of the course leaves (shared by the runner and its report)."""

from __future__ import annotations

from dataclasses import dataclass

from app.experiments.course import Leg
from app.experiments.time_series import TimeSeries
from app.learning import PreferenceMemory

OPERATOR, TOOL = "operator", "laser_vibrometer"  # the paper's case: one operator, the vibrometer
PAPER_TABLE2 = (0.0,) * 7
PAPER_TABLE3 = (0.0, -0.999, -0.999, -0.973, 0.531, -0.974, 0.529)
#: (place, transition that teaches it, transition that comes back near it)
RETRIEVALS = (("B", 2, 4), ("C", 3, 6), ("A", 5, 7))
FIGURE_TRANSITION = 6


@dataclass
class PaperRuns:
    """The three runs of the course and what the learning run's memory holds at the end."""

    legs: list[Leg]
    zero_state: TimeSeries  # Algorithm 1, no operator input
    plain: TimeSeries  # the camera controller alone at the nominal zoom
    learning: TimeSeries  # Algorithm 1 with the emulated operator
    memory: PreferenceMemory  # the learning run's memory
    preset: str
    near: float  # [m]
