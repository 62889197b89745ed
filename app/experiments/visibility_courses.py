"""The courses of the visibility experiment: what the operator's hand does on the GR jog.

A course is a list of steps, each turned into joystick axes (x, y, z, yaw, pitch) tick by
tick: :class:`MoveTo` jogs the tool point to a goal at 0.25 m/s (full deflection),
:class:`Turn` holds yaw and pitch deflections for a number of ticks, :class:`Hold` lets go.

- ``paper``: the course of the paper's section 5.2 (A → B → C → B̃ → Ã → C̃ → Ã, 5 mm short
  of the points on coming back), a 1 s pause after each transition; the tool never turns;
- ``yaw_turns``: to A, B and C in turn, and at each a full yaw of the tool (13 s at the
  jog's 0.5 rad/s: 372°), the case that hid the tool in 30 % of the ticks at A;
- ``crossing``: beside C the tool is yawed 85° toward the camera's side, so that its arm
  trails between the camera and the tool point, then jogged up and down (the arm crosses
  the line of sight) and back, and turned back.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import numpy as np

from app.control.tool_course import axes_toward
from app.experiments.course import paper_course

SPEED = 0.25  # [m/s] the operator jogs at full deflection
FULL_TURN_TICKS = 1300  # at 100 Hz: 13 s, a full yaw at 0.5 rad/s and 12° more
PAUSE_S = 1.0  # [s] after each transition
ARRIVED_M = 5e-4  # [m] a move ends this close to its goal


@dataclass(frozen=True)
class MoveTo:
    """Jog the tool point to ``goal`` [m, world]."""

    goal: tuple[float, float, float]
    label: str


@dataclass(frozen=True)
class Turn:
    """Hold the yaw and pitch axes at these deflections for ``seconds``."""

    yaw: float
    pitch: float
    seconds: float
    label: str


@dataclass(frozen=True)
class Hold:
    """Let go of the joystick for ``seconds``."""

    seconds: float
    label: str = "pause"


Step = MoveTo | Turn | Hold
COURSES = ("paper", "yaw_turns", "crossing")


def course_steps(name: str, locations: Mapping[str, np.ndarray]) -> list[Step]:
    """The steps of course ``name`` (one of :data:`COURSES`) over locations A, B, C [m]."""
    full_turn = FULL_TURN_TICKS / 100.0
    if name == "paper":
        steps: list[Step] = []
        for leg in paper_course(locations, 0.005):
            steps += [MoveTo(tuple(leg.goal), leg.label), Hold(PAUSE_S)]
        return steps
    if name == "yaw_turns":
        steps = []
        for place in "ABC":
            steps += [
                MoveTo(tuple(locations[place]), f"to {place}"),
                Hold(PAUSE_S),
                Turn(1.0, 0.0, full_turn, f"full yaw at {place}"),
                Hold(PAUSE_S),
            ]
        return steps
    if name == "crossing":
        c = np.asarray(locations["C"], dtype=float)
        turn = math.radians(85.0) / 0.5  # [s] 85° at the full 0.5 rad/s
        side = c + np.array([0.0, 0.3, 0.0])
        return [
            MoveTo(tuple(side), "beside C"),
            Hold(PAUSE_S),
            Turn(1.0, 0.0, turn, "arm toward the camera"),
            Hold(PAUSE_S),
            MoveTo(tuple(side + np.array([0.0, 0.0, 0.25])), "up across the line of sight"),
            Hold(PAUSE_S),
            MoveTo(tuple(side + np.array([-0.15, 0.0, -0.3])), "down across it"),
            Hold(PAUSE_S),
            MoveTo(tuple(side), "and back"),
            Hold(PAUSE_S),
            Turn(-1.0, 0.0, turn, "turned back"),
            Hold(PAUSE_S),
        ]
    raise ValueError(f"unknown course {name!r}; choose from {COURSES}")


def course_axes(
    steps: list[Step], tool_position, dt: float, max_speed: float, max_move_ticks: int = 1000
) -> Iterator[tuple[str, np.ndarray]]:
    """(step label, axes) for each tick; ``tool_position()`` [m] is read before each.

    ``max_speed`` [m/s] is the jog's speed at full deflection; a move that has not arrived
    after ``max_move_ticks`` ticks (10 s at 100 Hz, five times the longest move's time)
    gives up: the GR's clearance monitor may hold it short of the FR. Such a move's last
    tick is labelled with " (stalled)" appended.
    """
    for step in steps:
        if isinstance(step, MoveTo):
            goal = np.asarray(step.goal, dtype=float)
            for tick in range(max_move_ticks):
                tool = tool_position()
                if np.linalg.norm(goal - tool) < ARRIVED_M:
                    break
                axes = np.zeros(5)
                axes[:4] = axes_toward(tool, goal, speed=SPEED, max_speed=max_speed)
                last = tick == max_move_ticks - 1
                yield (f"{step.label} (stalled)" if last else step.label), axes
        elif isinstance(step, Turn):
            for _ in range(round(step.seconds / dt)):
                yield step.label, np.array([0.0, 0.0, 0.0, step.yaw, step.pitch])
        else:
            for _ in range(round(step.seconds / dt)):
                yield step.label, np.zeros(5)
