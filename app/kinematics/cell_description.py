"""The cell description: robot placements, tools and the paper's locations, from ``robots/cell.toml``.

All lengths in metres, angles in the file in degrees and here in radians.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from app.kinematics.errors import KinematicsError
from app.resources import CELL_FILE


@dataclass(frozen=True)
class Placement:
    """A rigid placement in the world frame: translation [m] and roll-pitch-yaw [rad]."""

    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]


@dataclass(frozen=True)
class Tool:
    """A tool the GR can carry, with its tool point (TCP) in the tool changer's frame."""

    name: str
    label: str
    tcp_xyz: tuple[float, float, float]  # [m]
    body_radius: float  # [m], radius of the collision cylinder from changer to TCP

    @property
    def length(self) -> float:
        """Distance from the tool changer to the tool point [m]."""
        return float(np.linalg.norm(self.tcp_xyz))


@dataclass(frozen=True)
class Location:
    """A named place of the paper's experiment (A, B, C) in the world frame."""

    name: str
    label: str
    position: tuple[float, float, float]  # [m]


#: Axis names of a KUKA controller in RSI: the arm's A1..A6 and the external axes E1..E6.
RSI_AXIS_NAMES = tuple(f"A{i}" for i in range(1, 7)) + tuple(f"E{i}" for i in range(1, 7))


@dataclass(frozen=True)
class RsiAxes:
    """One robot's RSI axis table (``[floor_robot.rsi]`` or ``[gantry_robot.rsi]``).

    Per model joint, in the model's joint order: the RSI axis name, and ``sign`` and
    ``offset`` of ``rsi_value = sign * model_value + offset`` (model values in degrees or
    millimetres, RSI values in degrees for A axes, millimetres for E axes); ``corr_min`` and
    ``corr_max`` are the static AXISCORR limits of the ``.rsix`` (relative to the KRL start
    pose; the KRL program replaces them at run time around the measured start pose);
    ``max_acceleration`` and ``max_jerk`` bound the setpoints the RSI driver sends
    (velocity comes from the URDF's joint limits, the data sheet). Empty tuples: the
    defaults of :data:`DEFAULT_MAX_ACCELERATION` and :data:`DEFAULT_MAX_JERK`.
    """

    axes: tuple[str, ...]
    sign: tuple[float, ...]  # +1 or -1
    offset: tuple[float, ...]  # [deg] (A axes) or [mm] (E axes)
    corr_min: tuple[float, ...]  # [deg] or [mm], <= 0
    corr_max: tuple[float, ...]  # [deg] or [mm], >= 0
    max_acceleration: tuple[float, ...] = ()  # [deg/s²] or [mm/s²], > 0
    max_jerk: tuple[float, ...] = ()  # [deg/s³] or [mm/s³], > 0

    def acceleration_limits(self) -> tuple[float, ...]:
        """``max_acceleration``, or each axis kind's default where the file gives none."""
        return self.max_acceleration or tuple(DEFAULT_MAX_ACCELERATION[a[0]] for a in self.axes)

    def jerk_limits(self) -> tuple[float, ...]:
        """``max_jerk``, or each axis kind's default where the file gives none."""
        return self.max_jerk or tuple(DEFAULT_MAX_JERK[a[0]] for a in self.axes)


#: Setpoint limits a KR 16 arm axis (A) and a gantry axis (E) accept comfortably, by axis
#: kind: [deg/s²] / [mm/s²], and jerk reaching that acceleration in 0.1 s.
DEFAULT_MAX_ACCELERATION = {"A": 1000.0, "E": 2000.0}
DEFAULT_MAX_JERK = {"A": 10000.0, "E": 20000.0}


@dataclass(frozen=True)
class CellDescription:
    """Everything about the cell that is data rather than code."""

    root: Path
    fr_urdf: Path
    fr_base: Placement
    fr_camera_frame: str
    fr_ready: tuple[float, ...]  # [rad]
    gr_urdf: Path
    gr_base: Placement
    gr_tool_frame: str
    gr_wrist_frame: str
    gr_flange_frame: str
    gr_home: tuple[float, ...]  # gantry [m] then arm [rad]
    structure_urdf: Path
    structure_base: Placement
    work_volume_min: tuple[float, float, float]  # [m]
    work_volume_max: tuple[float, float, float]  # [m]
    locations: dict[str, Location]
    tools: dict[str, Tool]
    fr_rsi: RsiAxes | None = None  # None: the cell file has no [floor_robot.rsi]
    gr_rsi: RsiAxes | None = None

    def tool(self, name: str) -> Tool:
        """The tool called ``name``; raises :class:`KinematicsError` listing the valid names."""
        try:
            return self.tools[name]
        except KeyError:
            raise KinematicsError(f"unknown tool {name!r}; available tools: {sorted(self.tools)}") from None

    def sample_work_points(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """``count`` uniform random points of the work volume, shape (count, 3) [m]."""
        low = np.asarray(self.work_volume_min)
        high = np.asarray(self.work_volume_max)
        return rng.uniform(low, high, size=(count, 3))


def _placement(table: dict, what: str) -> Placement:
    try:
        xyz = tuple(float(v) for v in table["base_xyz"])
        rpy = tuple(math.radians(float(v)) for v in table.get("base_rpy_deg", (0, 0, 0)))
    except (KeyError, TypeError, ValueError) as error:
        raise KinematicsError(f"{what}: bad or missing base_xyz/base_rpy_deg ({error})") from None
    if len(xyz) != 3 or len(rpy) != 3:
        raise KinematicsError(f"{what}: base_xyz and base_rpy_deg take three numbers each")
    return Placement((xyz[0], xyz[1], xyz[2]), (rpy[0], rpy[1], rpy[2]))


def _xyz(values: Any, what: str) -> tuple[float, float, float]:
    """Three coordinates [m] of the cell file, or a :class:`KinematicsError` naming ``what``."""
    try:
        x, y, z = (float(v) for v in values)
    except (TypeError, ValueError) as error:
        raise KinematicsError(f"{what}: needs three numbers ({error})") from None
    return x, y, z


def _rsi_axes(table: dict | None, what: str) -> RsiAxes | None:
    """The optional RSI axis table of one robot, checked for shape and sense."""
    if table is None:
        return None
    try:
        axes = tuple(str(a) for a in table["axes"])
        columns = {
            key: tuple(float(v) for v in table[key]) for key in ("sign", "offset", "corr_min", "corr_max")
        }
    except (KeyError, TypeError, ValueError) as error:
        raise KinematicsError(
            f"{what}.rsi: needs axes, sign, offset, corr_min and corr_max ({error!r})"
        ) from None
    if any(len(column) != len(axes) for column in columns.values()):
        raise KinematicsError(f"{what}.rsi: axes, sign, offset, corr_min and corr_max differ in length")
    unknown = [a for a in axes if a not in RSI_AXIS_NAMES]
    if unknown or len(set(axes)) != len(axes):
        raise KinematicsError(f"{what}.rsi: axes must be distinct names of {RSI_AXIS_NAMES}, got {axes}")
    if any(s not in (1.0, -1.0) for s in columns["sign"]):
        raise KinematicsError(f"{what}.rsi: every sign is 1 or -1")
    values = [v for column in columns.values() for v in column]
    if not all(math.isfinite(v) for v in values):
        raise KinematicsError(f"{what}.rsi: values must be finite")
    if any(lo > 0.0 or hi < 0.0 for lo, hi in zip(columns["corr_min"], columns["corr_max"], strict=True)):
        raise KinematicsError(f"{what}.rsi: need corr_min <= 0 <= corr_max on every axis")
    limits = {}
    for key in ("max_acceleration", "max_jerk"):
        try:
            limits[key] = tuple(float(v) for v in table.get(key, ()))
        except (TypeError, ValueError) as error:
            raise KinematicsError(f"{what}.rsi: {key} takes numbers ({error!r})") from None
        if limits[key] and (
            len(limits[key]) != len(axes) or not all(math.isfinite(v) and v > 0.0 for v in limits[key])
        ):
            raise KinematicsError(f"{what}.rsi: {key} needs one finite positive number per axis")
    return RsiAxes(
        axes,
        columns["sign"],
        columns["offset"],
        columns["corr_min"],
        columns["corr_max"],
        limits["max_acceleration"],
        limits["max_jerk"],
    )


def load_cell_description(path: Path | str | None = None) -> CellDescription:
    """Read the cell file (default: the packaged ``robots/cell.toml``); URDF paths are relative to it."""
    path = Path(path) if path is not None else CELL_FILE
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise KinematicsError(f"cannot read cell file {path}: {error}") from None
    root = path.parent
    try:
        fr, gr, st = data["floor_robot"], data["gantry_robot"], data["structure"]
        home = gr["home"]
        gr_home = tuple(float(v) for v in home[:3]) + tuple(math.radians(v) for v in home[3:])
        tools = {
            t["name"]: Tool(
                t["name"],
                t["label"],
                _xyz(t["tcp_xyz"], f"tool {t['name']} tcp_xyz"),
                float(t["body_radius"]),
            )
            for t in data["tools"]
        }
        locations = {
            name: Location(name, loc["label"], _xyz(loc["position"], f"location {name}"))
            for name, loc in data["locations"].items()
        }
        return CellDescription(
            root=root,
            fr_urdf=root / fr["urdf"],
            fr_base=_placement(fr, "floor_robot"),
            fr_camera_frame=fr["camera_frame"],
            fr_ready=tuple(math.radians(v) for v in fr["ready_deg"]),
            gr_urdf=root / gr["urdf"],
            gr_base=_placement(gr, "gantry_robot"),
            gr_tool_frame=gr["tool_frame"],
            gr_wrist_frame=gr["wrist_frame"],
            gr_flange_frame=gr["flange_frame"],
            gr_home=gr_home,
            structure_urdf=root / st["urdf"],
            structure_base=_placement(st, "structure"),
            work_volume_min=tuple(data["work_volume"]["min"]),
            work_volume_max=tuple(data["work_volume"]["max"]),
            locations=locations,
            tools=tools,
            fr_rsi=_rsi_axes(fr.get("rsi"), "floor_robot"),
            gr_rsi=_rsi_axes(gr.get("rsi"), "gantry_robot"),
        )
    except (KeyError, TypeError, ValueError, IndexError) as error:
        raise KinematicsError(f"cell file {path} is incomplete or malformed: {error!r}") from None
