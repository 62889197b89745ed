"""Fast joint updates for a robot drawn with :class:`viser.extras.ViserUrdf`.

``ViserUrdf.update_cfg`` recomputes every joint's transform through yourdfpy and sets
both the orientation and the position of every joint frame, fixed joints included:
about 2 ms per robot here, most of the scene thread's time. A joint's transform is
T_parent_child = T_origin · motion(q), and the motion of a revolute joint is a rotation
about its axis (only the frame's orientation changes), that of a prismatic joint a
translation along it (only the position changes). :class:`JointFrames` computes just
that, sets just the changed property of the moved joints' frames, and composes link
poses from the same transforms.

It reads the frame handles ViserUrdf made (``ViserUrdf._joint_frames``, one per joint
in ``urdf.joint_map`` order); :func:`joint_frames_for` answers None when that does not
hold, and the caller then uses ``update_cfg``.
"""

from __future__ import annotations

import math

import numpy as np
import yourdfpy
from viser import transforms as tf
from viser.extras import ViserUrdf

_MOVING = ("revolute", "continuous", "prismatic")


def _quaternion_product(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, ...]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _rotation_matrix(wxyz: tuple[float, ...]) -> np.ndarray:
    """The rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = wxyz
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


class JointFrames:
    """Updates the joint frames of one ViserUrdf robot from its actuated joints."""

    def __init__(self, urdf: yourdfpy.URDF, frames: list) -> None:
        self.parent_joint: dict[str, yourdfpy.Joint] = {}  # child link -> joint
        self._origin: dict[str, np.ndarray] = {}  # joint -> 4×4 T_origin
        self._local: dict[str, np.ndarray] = {}  # child link -> 4×4 T_parent_child now
        self._moving: list[tuple[yourdfpy.Joint, object, tuple[float, ...], np.ndarray]] = []
        frame_of = dict(zip(urdf.joint_map, frames, strict=True))
        for name, joint in urdf.joint_map.items():
            origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
            self._origin[name] = origin
            self._local[joint.child] = origin.copy()
            self.parent_joint[joint.child] = joint
        for name in urdf.actuated_joint_names:
            joint = urdf.joint_map[name]
            origin_wxyz = tuple(float(v) for v in tf.SO3.from_matrix(self._origin[name][:3, :3]).wxyz)
            axis = np.asarray(joint.axis, dtype=float)
            self._moving.append((joint, frame_of[name], origin_wxyz, axis / np.linalg.norm(axis)))
        self.base = urdf.base_link

    def update(self, q: np.ndarray) -> None:
        """Move the frames of the actuated joints to ``q`` (URDF actuated order)."""
        for (joint, frame, origin_wxyz, axis), value in zip(self._moving, q, strict=True):
            origin = self._origin[joint.name]
            local = self._local[joint.child]
            if joint.type == "prismatic":
                position = origin[:3, 3] + origin[:3, :3] @ (axis * float(value))
                local[:3, 3] = position
                frame.position = position
            else:
                half = 0.5 * float(value)
                s = math.sin(half)
                wxyz = _quaternion_product(origin_wxyz, (math.cos(half), *(s * axis)))
                local[:3, :3] = _rotation_matrix(wxyz)
                frame.wxyz = wxyz

    def link_transform(self, link: str) -> np.ndarray:
        """4×4 pose of ``link`` in the robot's base frame at the joints last set."""
        transform = np.eye(4)
        while link != self.base:
            joint = self.parent_joint[link]
            transform = self._local[link] @ transform
            link = joint.parent
        return transform


def joint_frames_for(view: ViserUrdf, urdf: yourdfpy.URDF) -> JointFrames | None:
    """A :class:`JointFrames` for ``view``, or None if it cannot drive that robot."""
    frames = getattr(view, "_joint_frames", None)
    if not isinstance(frames, list) or len(frames) != len(urdf.joint_map):
        return None
    if any(j.mimic is not None for j in urdf.joint_map.values()):
        return None
    if any(urdf.joint_map[n].type not in _MOVING for n in urdf.actuated_joint_names):
        return None
    return JointFrames(urdf, frames)
