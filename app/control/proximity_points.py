"""A near pair seen from one robot: its body point, the escape direction and its Jacobian."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.kinematics.cell_model import RobotIndex
from app.kinematics.configuration import CellConfiguration
from app.kinematics.distances import Proximity


@dataclass(frozen=True)
class ProximityRow:
    """Distance ``d`` [m] and ``ḋ = row · q̇`` for one robot's joint velocity q̇."""

    distance: float
    row: np.ndarray  # (dof,) [m/rad] or [m/m]: nᵀ J_p


def proximity_rows(
    configuration: CellConfiguration,
    robot: RobotIndex,
    proximities: list[Proximity],
    robot_is_a: bool,
) -> list[ProximityRow]:
    """For each pair, how the robot's joint velocity changes the distance.

    ``robot_is_a`` says whether the robot owns body ``a`` of the pairs (else body ``b``).
    Pairs whose body on this side is fixed to the world give no row. All rows come from one
    product (:meth:`CellConfiguration.distance_rows`).
    """
    if robot_is_a:
        moving = [p for p in proximities if p.a_joint != 0]
        joints = [p.a_joint for p in moving]
        points = [p.point_a for p in moving]
        normals = [p.normal for p in moving]
    else:
        moving = [p for p in proximities if p.b_joint != 0]
        joints = [p.b_joint for p in moving]
        points = [p.point_b for p in moving]
        normals = [-p.normal for p in moving]
    if not moving:
        return []
    rows = configuration.distance_rows(np.array(joints), np.array(points), np.array(normals), robot)
    return [ProximityRow(p.distance, row) for p, row in zip(moving, rows, strict=True)]
