"""One pinocchio model of the whole cell: the FR, the GR and the process structure.

Each robot is loaded from its own URDF with pinocchio (``buildModelFromUrdf`` and
``buildGeomFromUrdf``) and appended at its base placement (``appendModel``), so a single
forward-kinematics pass serves both robots and coal computes distances between them. The
configuration vector stacks the FR's six joints and the GR's nine (gantry x, y, z, then
A1..A6); :class:`RobotIndex` says where each robot's joints sit in it.
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from app.kinematics.cell_description import CellDescription, Placement, Tool
from app.kinematics.errors import KinematicsError


@dataclass(frozen=True)
class RobotIndex:
    """Where one robot's joints are in the cell's configuration and velocity vectors."""

    name: str
    joint_names: tuple[str, ...]
    q_slice: slice  # into the cell's q (every joint here has nq = nv = 1)
    lower: np.ndarray  # position limits [rad] or [m]
    upper: np.ndarray
    velocity_limit: np.ndarray  # [rad/s] or [m/s]

    @property
    def dof(self) -> int:
        """Number of joints."""
        return len(self.joint_names)


def _se3(placement: Placement) -> pin.SE3:
    rotation = pin.rpy.rpyToMatrix(*placement.rpy)
    return pin.SE3(rotation, np.asarray(placement.xyz, dtype=float))


def _load(urdf) -> tuple[pin.Model, pin.GeometryModel]:
    try:
        model = pin.buildModelFromUrdf(str(urdf))
        geometry = pin.buildGeomFromUrdf(model, str(urdf), pin.COLLISION)
    except (RuntimeError, ValueError, OSError) as error:
        raise KinematicsError(f"cannot load URDF {urdf}: {error}") from None
    return model, geometry


class CellModel:
    """The cell's kinematic and collision model, built once and shared by the controllers.

    Attributes:
        model, geometry: the combined pinocchio model and collision geometry model.
        fr, gr: where each robot's joints are in ``q``.
        fr_geometry, gr_geometry, structure_geometry: geometry-object indices by owner.
        pairs: collision pairs by group ("fr-gr", "fr-structure", "gr-structure"), each
            (pair index, first geometry, second geometry).
    """

    def __init__(self, description: CellDescription) -> None:
        self.description = description
        fr_model, fr_geom = _load(description.fr_urdf)
        gr_model, gr_geom = _load(description.gr_urdf)
        st_model, st_geom = _load(description.structure_urdf)
        names = {
            "fr": {g.name for g in fr_geom.geometryObjects},
            "gr": {g.name for g in gr_geom.geometryObjects},
            "structure": {g.name for g in st_geom.geometryObjects},
        }
        model, geometry = pin.Model(), pin.GeometryModel()
        for part, part_geom, placement in (
            (st_model, st_geom, description.structure_base),
            (fr_model, fr_geom, description.fr_base),
            (gr_model, gr_geom, description.gr_base),
        ):
            model, geometry = pin.appendModel(model, part, geometry, part_geom, 0, _se3(placement))
        self.model: pin.Model = model
        self.fr = self._robot_index("fr", fr_model)
        self.gr = self._robot_index("gr", gr_model)

        self.camera_frame = self.frame_id(description.fr_camera_frame)
        self.tool_frame = self.frame_id(description.gr_tool_frame)
        self.wrist_frame = self.frame_id(description.gr_wrist_frame)
        self.flange_frame = self.frame_id(description.gr_flange_frame)
        # The frames whose world poses every configuration update computes: the camera and
        # each point the camera may follow (CameraControlParameters.target_point).
        self.tracked_frames = (self.camera_frame, self.tool_frame, self.wrist_frame, self.flange_frame)
        self._tool_mount = pin.SE3(self.model.frames[self.tool_frame].placement)

        # One collision cylinder per tool, from the changer's face to its tool point; only the
        # selected tool's cylinder takes part in distance queries.
        self.tool_geometry: dict[str, int] = {}
        for tool in description.tools.values():
            index = geometry.addGeometryObject(self._tool_object(tool))
            self.tool_geometry[tool.name] = index
            names["gr"].add(geometry.geometryObjects[index].name)
        self.geometry: pin.GeometryModel = geometry
        by_owner: dict[str, list[int]] = {"fr": [], "gr": [], "structure": []}
        for index, obj in enumerate(geometry.geometryObjects):
            owner = next(o for o, n in names.items() if obj.name in n)
            by_owner[owner].append(index)
        self.fr_geometry = tuple(by_owner["fr"])
        self.gr_geometry = tuple(by_owner["gr"])
        self.structure_geometry = tuple(by_owner["structure"])
        # Collision pairs are fixed here, before any GeometryData is made from the model.
        self.pairs: dict[str, list[tuple[int, int, int]]] = {}
        for group, first, second in (
            ("fr-gr", self.fr_geometry, self.gr_geometry),
            ("fr-structure", self.fr_geometry, self.structure_geometry),
            ("gr-structure", self.gr_geometry, self.structure_geometry),
        ):
            self.pairs[group] = []
            for i in first:
                for j in second:
                    geometry.addCollisionPair(pin.CollisionPair(i, j))
                    pair_id = geometry.findCollisionPair(pin.CollisionPair(i, j))
                    self.pairs[group].append((pair_id, i, j))
        self.tool_name = ""
        self.select_tool(next(iter(description.tools)))

    # -- construction helpers -------------------------------------------------------------
    def _robot_index(self, name: str, part: pin.Model) -> RobotIndex:
        joint_names = tuple(part.names[i] for i in range(1, part.njoints))
        ids = [self.model.getJointId(j) for j in joint_names]
        starts = [self.model.joints[i].idx_q for i in ids]
        if starts != list(range(starts[0], starts[0] + len(ids))):
            raise KinematicsError(f"joints of {name} are not contiguous in the cell model")
        q_slice = slice(starts[0], starts[0] + len(ids))
        return RobotIndex(
            name=name,
            joint_names=joint_names,
            q_slice=q_slice,
            lower=np.array(self.model.lowerPositionLimit[q_slice]),
            upper=np.array(self.model.upperPositionLimit[q_slice]),
            velocity_limit=np.array(self.model.velocityLimit[q_slice]),
        )

    def _tool_object(self, tool: Tool) -> pin.GeometryObject:
        """The collision cylinder of ``tool``: from the changer's face to the tool point.

        ``self._tool_mount`` is the URDF's ``tool`` frame (the changer's face) in the frame
        of its parent joint, as loaded; the tool point is ``tcp_xyz`` in that frame. The
        cylinder's local placement (its z axis along changer→TCP, centred halfway) is
        composed with that placement once, giving the geometry's placement in the joint
        frame, which is what pinocchio's ``GeometryObject`` takes.
        """
        face = self.model.frames[self.tool_frame]
        tcp = np.asarray(tool.tcp_xyz, dtype=float)
        length = float(np.linalg.norm(tcp))
        if length <= 0.0:
            raise KinematicsError(f"tool {tool.name!r} has a zero-length tool point offset")
        axis = tcp / length
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix()
        placement = self._tool_mount * pin.SE3(rotation, 0.5 * tcp)
        return pin.GeometryObject(
            f"tool_{tool.name}",
            face.parentJoint,
            face.parentFrame,
            placement,
            coal.Cylinder(tool.body_radius, length),
        )

    # -- public API -------------------------------------------------------------------
    def frame_id(self, name: str) -> int:
        """Index of frame ``name``; raises :class:`KinematicsError` if the cell has none."""
        if not self.model.existFrame(name):
            raise KinematicsError(f"the cell model has no frame {name!r}")
        return self.model.getFrameId(name)

    def select_tool(self, name: str) -> Tool:
        """Make ``name`` the GR's tool: moves the ``tool`` frame to its TCP, swaps collision."""
        tool = self.description.tool(name)
        offset = pin.SE3(np.eye(3), np.asarray(tool.tcp_xyz, dtype=float))
        self.model.frames[self.tool_frame].placement = self._tool_mount * offset
        self.tool_name = name
        return tool

    def neutral(self) -> np.ndarray:
        """The cell configuration with the FR at its ready pose and the GR at home."""
        q = np.zeros(self.model.nq)
        q[self.fr.q_slice] = self.description.fr_ready
        q[self.gr.q_slice] = self.description.gr_home
        return q
