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
    """
    rows = []
    for near in proximities:
        if robot_is_a:
            joint, point, normal = near.a_joint, near.point_a, near.normal
        else:
            joint, point, normal = near.b_joint, near.point_b, -near.normal
        if joint == 0:
            continue  # a body fixed to the world: the robot's joints do not move it
        jacobian = configuration.point_jacobian(joint, point, robot)
        rows.append(ProximityRow(near.distance, normal @ jacobian))
    return rows
