"""Fast joint updates for a robot drawn with :class:`viser.extras.ViserUrdf`.

``ViserUrdf.update_cfg`` recomputes every joint's transform through yourdfpy and sets
both the orientation and the position of every joint frame, fixed joints included: most
of the scene thread's time (docs/performance.md, ``bench scene``). A joint's transform is
T_parent_child = T_origin · motion(q), and the motion of a revolute joint is a rotation
about its axis (only the frame's orientation changes), that of a prismatic joint a
translation along it (only the position changes). :class:`JointFrames` computes just
that with :mod:`viser.transforms` (all joints of a robot in one batch), sets just the
changed property of the actuated joints' frames, and composes link poses from the same
transforms.

It finds the frames ViserUrdf made by their names in the scene
(``scene.get_handle_by_name``): ViserUrdf names a joint's frame after the links from the
base to the joint's child, under ``{root}/visual``. :func:`joint_frames_for` answers None
when a frame is not found there, and the caller then uses ``update_cfg``.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import viser
import yourdfpy
from viser import transforms as tf

_MOVING = ("revolute", "continuous", "prismatic")


class JointFrames:
    """Updates the joint frames of one ViserUrdf robot from its actuated joints.

    Parameters:
        urdf: the robot's model (the one ViserUrdf drew).
        frames: the scene frame of every joint of ``urdf``, by joint name.
    """

    def __init__(self, urdf: yourdfpy.URDF, frames: Mapping[str, viser.SceneNodeHandle]) -> None:
        self.parent_joint: dict[str, yourdfpy.Joint] = {}  # child link -> joint
        self._local: dict[str, np.ndarray] = {}  # child link -> 4×4 T_parent_child now
        for joint in urdf.joint_map.values():
            origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
            self._local[joint.child] = origin.copy()
            self.parent_joint[joint.child] = joint
        actuated = [urdf.joint_map[name] for name in urdf.actuated_joint_names]
        self._frames = [frames[joint.name] for joint in actuated]
        self._children = [joint.child for joint in actuated]
        origins = np.array([self._local[joint.child] for joint in actuated]).reshape(-1, 4, 4)
        axes = np.array([joint.axis for joint in actuated], dtype=float).reshape(-1, 3)
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        prismatic = np.array([joint.type == "prismatic" for joint in actuated], dtype=bool)
        self._turning = np.flatnonzero(~prismatic)  # indices into the actuated joints
        self._sliding = np.flatnonzero(prismatic)
        self._turning_axes = axes[self._turning]
        self._turning_origin = tf.SO3.from_matrix(origins[self._turning, :3, :3])
        self._sliding_axes = axes[self._sliding]
        self._sliding_rotation = origins[self._sliding, :3, :3]
        self._sliding_origin = origins[self._sliding, :3, 3]  # [m]
        self.base = urdf.base_link

    def update(self, q: np.ndarray) -> None:
        """Move the frames of the actuated joints to ``q`` (URDF actuated order; rad or m)."""
        q = np.asarray(q, dtype=float)
        if self._turning.size:
            rotation = self._turning_origin @ tf.SO3.exp(self._turning_axes * q[self._turning, None])
            matrices, wxyzs = rotation.as_matrix(), rotation.wxyz
            for k, i in enumerate(self._turning):
                self._local[self._children[i]][:3, :3] = matrices[k]
                self._frames[i].wxyz = wxyzs[k]
        if self._sliding.size:
            offsets = self._sliding_axes * q[self._sliding, None]  # [m] along each axis
            positions = self._sliding_origin + np.einsum("nij,nj->ni", self._sliding_rotation, offsets)
            for k, i in enumerate(self._sliding):
                self._local[self._children[i]][:3, 3] = positions[k]
                self._frames[i].position = positions[k]

    def link_transform(self, link: str) -> np.ndarray:
        """4×4 pose of ``link`` in the robot's base frame at the joints last set."""
        transform = np.eye(4)
        while link != self.base:
            joint = self.parent_joint[link]
            transform = self._local[link] @ transform
            link = joint.parent
        return transform


def frame_name(root: str, urdf: yourdfpy.URDF, link: str) -> str:
    """The scene name ViserUrdf (``root_node_name=root``) gives the frame of ``link``."""
    chain = []
    parent_of = {joint.child: joint.parent for joint in urdf.joint_map.values()}
    while link != urdf.base_link:
        chain.append(link)
        link = parent_of[link]
    return "/".join([f"{root}/visual".replace("//", "/"), *reversed(chain)])


def joint_frames_for(server: viser.ViserServer, root: str, urdf: yourdfpy.URDF) -> JointFrames | None:
    """A :class:`JointFrames` for the ViserUrdf of ``urdf`` drawn at ``root`` in ``server``'s
    scene, or None if it cannot drive that robot.

    None when a joint's frame is not in the scene under its ViserUrdf name, when collision
    meshes were drawn too (a second set of frames that ``update_cfg`` also moves), or for
    mimic joints and actuated joints other than revolute, continuous and prismatic.
    """
    if any(j.mimic is not None for j in urdf.joint_map.values()):
        return None
    if any(urdf.joint_map[n].type not in _MOVING for n in urdf.actuated_joint_names):
        return None
    if server.scene.get_handle_by_name(f"{root}/collision".replace("//", "/")) is not None:
        return None
    frames: dict[str, viser.SceneNodeHandle] = {}
    for name, joint in urdf.joint_map.items():
        frame = server.scene.get_handle_by_name(frame_name(root, urdf, joint.child))
        if frame is None:
            return None
        frames[name] = frame
    return JointFrames(urdf, frames)
