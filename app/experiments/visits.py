"""The seeded visit schedule of the operator study: points of interest, tools, sessions.

The structure has ``points`` points of interest (valves, gauges, flanges), each worked
with one tool (round robin over the tools). In each session every operator visits
``visits`` of them, drawn at random, and stops the GR within ``scatter`` metres of the
point (never exactly at it). Sessions interleave: session 1 of every operator, then
session 2, … (shifts), which matters only to a memory shared between operators. The
schedule depends on the seed alone, so every learner sees the same visits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Visit:
    """One stop of the GR for one operation."""

    session: int  # 1..S
    operator: int  # index into the operators
    index: int  # 0.. within the operator's session
    point: int  # which point of interest
    tool: str
    position: np.ndarray  # [m] where the GR tool stops


def points_of_interest(
    count: int,
    tools: Sequence[str],
    volume_min: np.ndarray,
    volume_max: np.ndarray,
    rng: np.random.Generator,
) -> list[tuple[np.ndarray, str]]:
    """``count`` random points [m] of the work volume, each with its tool."""
    points = rng.uniform(np.asarray(volume_min), np.asarray(volume_max), size=(count, 3))
    return [(points[i], tools[i % len(tools)]) for i in range(count)]


def schedule(
    pois: Sequence[tuple[np.ndarray, str]],
    operators: int,
    sessions: int,
    visits: int,
    rng: np.random.Generator,
    scatter: float = 0.01,  # [m] per axis, uniform
) -> list[Visit]:
    """All visits in the order they happen."""
    out = []
    for session in range(1, sessions + 1):
        for operator in range(operators):
            for index, point in enumerate(rng.integers(len(pois), size=visits)):
                centre, tool = pois[int(point)]
                position = centre + rng.uniform(-scatter, scatter, size=3)
                out.append(Visit(session, operator, index, int(point), tool, position))
    return out
