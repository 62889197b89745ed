"""Kinematic models of the cell from its URDFs (pinocchio): frames, Jacobians, distances."""

from app.kinematics.cell_description import (
    CellDescription,
    Location,
    RsiAxes,
    Tool,
    load_cell_description,
)
from app.kinematics.cell_model import CellModel, RobotIndex
from app.kinematics.configuration import CellConfiguration
from app.kinematics.distances import DistanceQuery, Proximity
from app.kinematics.errors import KinematicsError

__all__ = [
    "CellConfiguration",
    "CellDescription",
    "CellModel",
    "DistanceQuery",
    "KinematicsError",
    "Location",
    "Proximity",
    "RobotIndex",
    "RsiAxes",
    "Tool",
    "load_cell_description",
]
