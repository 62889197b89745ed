"""The cell's geometry recomputed without :class:`~app.kinematics.CellModel`.

Tests of the collision model must not share its code, or they share its bugs. Here the
cell is rebuilt from the same files by other implementations: ``robots/cell.toml`` read
with :mod:`tomllib`, the URDFs with yourdfpy (its own parser and forward kinematics), base
rotations with scipy, and coal shapes built from the URDFs' ``<collision>`` elements. Only
joint names tie a configuration to yourdfpy's joints.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache

import coal
import numpy as np
import yourdfpy
from scipy.spatial.transform import Rotation

from app import ROBOTS_DIR

CELL_FILE = ROBOTS_DIR / "cell.toml"


@dataclass(frozen=True)
class Body:
    """One URDF collision element in the world: its link, index, world pose and coal shape."""

    robot: str  # "floor_robot", "gantry_robot" or "structure"
    link: str
    index: int  # among the link's <collision> elements
    world: np.ndarray  # 4×4 [m]
    shape: coal.CollisionGeometry

    @property
    def transform(self) -> coal.Transform3s:
        """The world pose as coal takes it."""
        return coal.Transform3s(self.world[:3, :3], self.world[:3, 3])


@cache
def cell_file() -> dict:
    """``robots/cell.toml`` as parsed by tomllib (lengths [m], angles [deg])."""
    return tomllib.loads(CELL_FILE.read_text())


@cache
def urdf(robot: str) -> yourdfpy.URDF:
    """The URDF of ``robot`` (a table of the cell file) loaded by yourdfpy."""
    path = ROBOTS_DIR / cell_file()[robot]["urdf"]
    return yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)


def world_from_base(robot: str) -> np.ndarray:
    """4×4 base placement of ``robot`` from the cell file (rpy: fixed-axis x, y, z)."""
    table = cell_file()[robot]
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_euler(
        "xyz", table.get("base_rpy_deg", [0, 0, 0]), degrees=True
    ).as_matrix()
    matrix[:3, 3] = table["base_xyz"]
    return matrix


def link_pose(robot: str, link: str, joints: dict[str, float] | None = None) -> np.ndarray:
    """4×4 world pose of ``link`` with the named joints at the given positions [rad] or [m]."""
    model = urdf(robot)
    model.update_cfg({name: 0.0 for name in model.actuated_joint_names} | (joints or {}))
    return world_from_base(robot) @ model.get_transform(link)


def _shape(geometry: yourdfpy.Geometry) -> coal.CollisionGeometry:
    if geometry.box is not None:
        return coal.Box(*np.asarray(geometry.box.size, dtype=float))
    if geometry.cylinder is not None:
        return coal.Cylinder(float(geometry.cylinder.radius), float(geometry.cylinder.length))
    if geometry.sphere is not None:
        return coal.Sphere(float(geometry.sphere.radius))
    raise ValueError(f"no coal shape for {geometry}")


def collision_bodies(robot: str, joints: dict[str, float] | None = None) -> list[Body]:
    """Every ``<collision>`` element of ``robot``'s URDF, placed in the world."""
    model = urdf(robot)
    model.update_cfg({name: 0.0 for name in model.actuated_joint_names} | (joints or {}))
    base = world_from_base(robot)
    bodies = []
    for link in model.robot.links:
        for index, element in enumerate(link.collisions):
            origin = np.eye(4) if element.origin is None else element.origin
            world = base @ model.get_transform(link.name) @ origin
            bodies.append(Body(robot, link.name, index, world, _shape(element.geometry)))
    return bodies


def tools() -> dict[str, dict]:
    """The cell file's tools by name (``tcp_xyz`` [m] in the changer face's frame)."""
    return {tool["name"]: tool for tool in cell_file()["tools"]}


def tool_ends(tool: str, gr_joints: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """World positions [m] of the changer's face (the URDF ``tool`` link) and the tool point."""
    frame = cell_file()["gantry_robot"]["tool_frame"]
    face = link_pose("gantry_robot", frame, gr_joints)
    point = face @ np.array([*tools()[tool]["tcp_xyz"], 1.0])
    return face[:3, 3].copy(), point[:3]


def tool_body(tool: str, gr_joints: dict[str, float]) -> Body:
    """The tool as a cylinder from the changer's face to the tool point, built here."""
    face, point = tool_ends(tool, gr_joints)
    axis = point - face
    length = float(np.linalg.norm(axis))
    rotation, _ = Rotation.align_vectors([axis / length], [[0.0, 0.0, 1.0]])
    world = np.eye(4)
    world[:3, :3] = rotation.as_matrix()
    world[:3, 3] = 0.5 * (face + point)
    shape = coal.Cylinder(float(tools()[tool]["body_radius"]), length)
    return Body("gantry_robot", f"tool_{tool}", 0, world, shape)


def distance(a: Body, b: Body) -> float:
    """coal's signed distance [m] between two bodies (negative when they overlap)."""
    return float(
        coal.distance(
            a.shape, a.transform, b.shape, b.transform, coal.DistanceRequest(), coal.DistanceResult()
        )
    )
