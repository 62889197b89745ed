"""The tie between a robot's model joints and its controller's RSI axes (``robots/cell.toml``).

Per joint, in the model's order: ``rsi_value = sign * model_value + offset``, where model
values are in degrees for revolute joints and millimetres for prismatic ones, and RSI values
in degrees (A1..A6) or millimetres (E1..E6, linear external axes). The model itself works in
radians and metres; :class:`AxisMapping` converts both ways and carries the AXISCORR limits
(in RSI units, relative to the RSI start pose).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.kinematics import CellModel, RobotIndex, RsiAxes

_MM_PER_M = 1000.0
_DEG_PER_RAD = 180.0 / math.pi


@dataclass(frozen=True)
class AxisMapping:
    """Model joints [rad]/[m] ↔ RSI axes [deg]/[mm] of one robot."""

    axes: tuple[str, ...]  # RSI axis of each model joint
    sign: np.ndarray  # +1 or -1 per joint
    offset: np.ndarray  # [deg] or [mm] per joint
    prismatic: np.ndarray  # bool per joint: model value in m (else rad)
    corr_min: np.ndarray  # static AXISCORR lower limit of the .rsix [deg] or [mm] per joint
    corr_max: np.ndarray
    max_acceleration: np.ndarray  # setpoint limit [deg/s²] or [mm/s²] per joint
    max_jerk: np.ndarray  # setpoint limit [deg/s³] or [mm/s³] per joint

    @classmethod
    def from_table(cls, table: RsiAxes, prismatic: Sequence[bool]) -> AxisMapping:
        """The mapping of a cell-file table, for joints that are prismatic or not."""
        if len(prismatic) != len(table.axes):
            raise ValueError(f"the RSI table has {len(table.axes)} axes for {len(prismatic)} joints")
        return cls(
            axes=tuple(table.axes),
            sign=np.asarray(table.sign, dtype=float),
            offset=np.asarray(table.offset, dtype=float),
            prismatic=np.asarray(prismatic, dtype=bool),
            corr_min=np.asarray(table.corr_min, dtype=float),
            corr_max=np.asarray(table.corr_max, dtype=float),
            max_acceleration=np.asarray(table.acceleration_limits(), dtype=float),
            max_jerk=np.asarray(table.jerk_limits(), dtype=float),
        )

    @property
    def dof(self) -> int:
        """Number of joints (and axes)."""
        return len(self.axes)

    @property
    def external_axes(self) -> tuple[str, ...]:
        """The E axes of the mapping, in E-number order (those the ``<Sen>`` EK carries)."""
        return tuple(sorted(a for a in self.axes if a.startswith("E")))

    @property
    def unit_scale(self) -> np.ndarray:
        """Model unit to mapping unit per joint: 1000 mm/m or 180/π deg/rad."""
        return np.where(self.prismatic, _MM_PER_M, _DEG_PER_RAD)

    def to_rsi(self, q: np.ndarray) -> np.ndarray:
        """RSI axis values [deg]/[mm] of model joint positions ``q`` [rad]/[m]."""
        return self.sign * (np.asarray(q, dtype=float) * self.unit_scale) + self.offset

    def to_model(self, rsi: np.ndarray) -> np.ndarray:
        """Model joint positions [rad]/[m] of RSI axis values [deg]/[mm]."""
        return (self.sign * (np.asarray(rsi, dtype=float) - self.offset)) / self.unit_scale

    def rate_to_rsi(self, rate: np.ndarray) -> np.ndarray:
        """Magnitudes of joint rates [rad/s]/[m/s] in RSI units [deg/s]/[mm/s]."""
        return np.abs(np.asarray(rate, dtype=float)) * self.unit_scale

    def limits_to_rsi(self, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint limits [rad]/[m] as lowest and highest RSI values (a sign of -1 swaps them)."""
        a, b = self.to_rsi(lower), self.to_rsi(upper)
        return np.minimum(a, b), np.maximum(a, b)

    def values_by_axis(self, rsi: np.ndarray) -> dict[str, float]:
        """RSI values keyed by axis name."""
        return {axis: float(v) for axis, v in zip(self.axes, rsi, strict=True)}

    def from_axis_values(self, values: dict[str, float]) -> np.ndarray:
        """RSI values in model joint order from values keyed by axis name."""
        return np.array([values[axis] for axis in self.axes], dtype=float)


def prismatic_joints(cell: CellModel, robot: RobotIndex) -> tuple[bool, ...]:
    """Whether each joint of ``robot`` is prismatic, from the pinocchio model's joint types."""
    kinds = []
    for name in robot.joint_names:
        short = cell.model.joints[cell.model.getJointId(name)].shortname()
        # JointModelPX/PY/PZ/PrismaticUnaligned; revolute ones are JointModelR...
        kinds.append(short.startswith("JointModelP") and "Planar" not in short)
    return tuple(kinds)


def robot_mapping(cell: CellModel, robot: str) -> AxisMapping:
    """The RSI mapping of ``robot`` ("fr" or "gr") from the cell file; ValueError without one."""
    index = cell.fr if robot == "fr" else cell.gr
    table = cell.description.fr_rsi if robot == "fr" else cell.description.gr_rsi
    if table is None:
        section = "floor_robot" if robot == "fr" else "gantry_robot"
        raise ValueError(f"the cell file has no [{section}.rsi] table")
    return AxisMapping.from_table(table, prismatic_joints(cell, index))
