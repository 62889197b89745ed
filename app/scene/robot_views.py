"""The robots and the process structure in the viser scene, from their URDFs.

Each robot is a yourdfpy model drawn with :class:`viser.extras.ViserUrdf` under a
frame at its base placement. ``ViserUrdf.update_cfg`` sets every link's frame (its cost:
docs/performance.md, ``bench scene``), so a robot is redrawn only when its joints moved,
and then through :class:`~app.scene.joint_frames.JointFrames`, which sets only the
actuated joints' frames and also gives link poses (the FR camera frame, the GR tool mount).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import viser
import yourdfpy
from viser import transforms as tf
from viser.extras import ViserUrdf

from app.kinematics.cell_description import Placement, Tool
from app.scene.joint_frames import joint_frames_for

Q_TOLERANCE = 1e-6  # [rad] or [m]: smaller joint changes do not redraw a robot
TOOL_RGB = (60, 160, 90)


def load_urdf(path: Path) -> yourdfpy.URDF:
    """A yourdfpy model with its visual scene graph (primitives, no mesh files)."""
    return yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=True)


def placement_matrix(placement: Placement) -> np.ndarray:
    """4×4 world transform of a base placement (rpy as roll about x, pitch y, yaw z)."""
    matrix = np.eye(4)
    matrix[:3, :3] = tf.SO3.from_rpy_radians(*placement.rpy).as_matrix()
    matrix[:3, 3] = placement.xyz
    return matrix


class RobotView:
    """One URDF in the scene at its base placement, redrawn when its joints change."""

    def __init__(self, server: viser.ViserServer, name: str, urdf_path: Path, base: Placement):
        self.urdf = load_urdf(urdf_path)
        self.world_from_base = placement_matrix(base)
        self.root = f"/{name}"
        server.scene.add_frame(
            self.root,
            show_axes=False,
            position=base.xyz,
            wxyz=tf.SO3.from_rpy_radians(*base.rpy).wxyz,
        )
        self._view = ViserUrdf(server, self.urdf, root_node_name=self.root)
        # Once through update_cfg: it places every frame, fixed joints and joint origins
        # included; afterwards only the moving part of the moved joints changes.
        self._view.update_cfg(np.zeros(len(self.urdf.actuated_joint_names)))
        self._frames = joint_frames_for(server, self.root, self.urdf)  # None: keep update_cfg
        self.joint_names: tuple[str, ...] = tuple(self.urdf.actuated_joint_names)
        self.q: np.ndarray | None = None  # joints last drawn
        self.updates = 0  # how many times the robot was redrawn

    def update(self, q: np.ndarray) -> bool:
        """Draw the robot at ``q`` (URDF actuated-joint order); False if it had not moved."""
        q = np.asarray(q, dtype=float)
        if self.q is not None and np.allclose(q, self.q, rtol=0.0, atol=Q_TOLERANCE):
            return False
        if q.shape != (len(self.joint_names),):
            raise ValueError(f"{self.root}: expected {len(self.joint_names)} joints, got {q.shape}")
        if self._frames is not None:
            self._frames.update(q)
        else:
            self._view.update_cfg(q)
        self.q = q.copy()
        self.updates += 1
        return True

    @property
    def fast(self) -> bool:
        """Whether joints move through :class:`JointFrames` rather than ``update_cfg``."""
        return self._frames is not None

    def world_transform(self, link: str) -> np.ndarray:
        """4×4 world pose of ``link`` at the joints last drawn."""
        if self._frames is not None:
            return self.world_from_base @ self._frames.link_transform(link)
        return self.world_from_base @ self.urdf.get_transform(link)


class ToolBody:
    """The mounted tool: a cylinder from the tool changer's face to the tool point (TCP).

    The cylinder hangs under a frame that follows the GR's ``tool`` link (the changer's
    face, before any TCP offset) and is rebuilt when the tool changes.
    """

    def __init__(self, server: viser.ViserServer, name: str = "/gr_tool"):
        self.server = server
        self.root = name
        self.frame = server.scene.add_frame(name, show_axes=False)
        self.tool: Tool | None = None

    def update(self, world_from_mount: np.ndarray, tool: Tool) -> None:
        """Place the tool at the mount pose; rebuild its body if ``tool`` changed."""
        if tool != self.tool:
            self._build(tool)
        self.frame.wxyz = tf.SO3.from_matrix(world_from_mount[:3, :3]).wxyz
        self.frame.position = world_from_mount[:3, 3]

    def tool_point(self) -> np.ndarray:
        """World position of the TCP as drawn [m]."""
        rotation = tf.SO3(np.asarray(self.frame.wxyz)).as_matrix()
        offset = np.asarray(self.tool.tcp_xyz if self.tool else (0.0, 0.0, 0.0))
        return np.asarray(self.frame.position) + rotation @ offset

    def _build(self, tool: Tool) -> None:
        tcp = np.asarray(tool.tcp_xyz, dtype=float)
        axis = tcp / max(tool.length, 1e-9)
        # Rotate the cylinder's local z onto the changer→TCP direction.
        rotation = _rotation_from_z(axis)
        self.server.scene.add_cylinder(
            f"{self.root}/body",
            radius=tool.body_radius,
            height=tool.length,
            color=TOOL_RGB,
            wxyz=tf.SO3.from_matrix(rotation).wxyz,
            position=0.5 * tcp,
            cast_shadow=False,
        )
        self.server.scene.add_icosphere(
            f"{self.root}/tcp", radius=0.012, color=(250, 200, 40), position=tcp, cast_shadow=False
        )
        self.tool = tool


def _rotation_from_z(axis: np.ndarray) -> np.ndarray:
    """A rotation taking +z onto the unit vector ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, axis)
    s, c = float(np.linalg.norm(v)), float(z @ axis)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]]) / s
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def add_structure(server: viser.ViserServer, urdf_path: Path, base: Placement) -> ViserUrdf:
    """The process structure, static: drawn once at its base placement."""
    server.scene.add_frame(
        "/structure",
        show_axes=False,
        position=base.xyz,
        wxyz=tf.SO3.from_rpy_radians(*base.rpy).wxyz,
    )
    view = ViserUrdf(server, load_urdf(urdf_path), root_node_name="/structure")
    view.update_cfg(np.zeros(0))
    return view
