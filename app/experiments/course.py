"""The experimentation case of section 5.2: A → B → C → B̃ → Ã → C̃ → Ã, with pauses.

A is an overview point, B and C measurement points (``robots/cell.toml``). X̃ means
"near X, not exactly at it": the operator comes back and stops ``near`` metres short
of X on the way in, i.e. at X + near · unit(previous − X). The two visits near A come
from different sides (from B̃ and from C̃), so they are different points.

The operator moves the GR in ``segments`` straight pieces per transition and stops for
``pause`` seconds after each (longer at the goal): this is what gives Fig. 6 its stair steps ("the stair-like
look of the graph is due to operator pausing when moving the operation robot").
The operator corrects the zoom at the end of transitions 2, 3 and 5 (at B, C and near A).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

TILDE = "\u0303"  # combining tilde: "B" + TILDE renders as B̃


@dataclass(frozen=True)
class Leg:
    """One transition of the course."""

    transition: int  # 1..7, as in Tables 2 and 3
    label: str  # the tables' "Location" column, e.g. "C → B̃"
    goal: np.ndarray  # [m] where the GR tool stops
    place: str  # the location it stops at or near: "A", "B" or "C"
    teach: bool  # whether the operator corrects the zoom at the end (transitions 2, 3, 5)


def near(name: str) -> str:
    """The label of a point near location ``name`` (B → B̃)."""
    return name + TILDE


def paper_course(locations: Mapping[str, np.ndarray], near_distance: float) -> list[Leg]:
    """The seven transitions of section 5.2 over locations A, B, C [m].

    ``near_distance`` [m] is how far short of B, A, C the operator stops on returning.
    """
    if near_distance < 0.0:
        raise ValueError("near_distance must be >= 0")
    A, B, C = (np.asarray(locations[name], dtype=float) for name in "ABC")

    def short_of(point: np.ndarray, coming_from: np.ndarray) -> np.ndarray:
        """The point near_distance short of ``point`` on the way in from ``coming_from``."""
        way = coming_from - point
        return point + near_distance * way / np.linalg.norm(way)

    b_near = short_of(B, C)
    a_near_1 = short_of(A, b_near)
    c_near = short_of(C, a_near_1)
    a_near_2 = short_of(A, c_near)
    return [
        Leg(1, "A", A, "A", False),
        Leg(2, "A → B", B, "B", True),
        Leg(3, "B → C", C, "C", True),
        Leg(4, f"C → {near('B')}", b_near, "B", False),
        Leg(5, f"{near('B')} → {near('A')}", a_near_1, "A", True),
        Leg(6, f"{near('A')} → {near('C')}", c_near, "C", False),
        Leg(7, f"{near('C')} → {near('A')}", a_near_2, "A", False),
    ]


def waypoints(start: np.ndarray, goal: np.ndarray, segments: int) -> list[np.ndarray]:
    """``segments`` equal straight pieces from start to goal: their end points [m]."""
    if segments < 1:
        raise ValueError("segments must be >= 1")
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    return [start + (goal - start) * (i / segments) for i in range(1, segments + 1)]
