"""The camera's line of sight to the tool point in the scene, and what blocks it.

Every control tick measures the line of sight (:mod:`app.kinematics.line_of_sight`): a
capsule of radius 1 cm from 2 cm in front of the camera to the tool point, and the GR and
structure bodies it touches. The scene draws that capsule's segment as a translucent
cylinder as thick as the capsule (the camera's optical axis, drawn inside it, mostly runs
along it), green while nothing touches it (clearance > 0) and red when something does,
and draws each blocking body's collision shape in translucent red over it
(:class:`~app.scene.sight_blockers.SightBlockers`); a body that no longer blocks loses its
highlight. Whether the tool is inside the camera's field of view is what the view cone
shows, not the line.

The nodes are each browser's own (``client.scene``), so that a browser can switch them
off and a viewport that looks through the camera shows none, as the operator's video
monitor shows no overlay. :meth:`SightLine.follow` keeps what there is to draw;
:meth:`SightLine.sync` sends a browser only what changed since it was last sent: nothing
while the cell stands still.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import viser
from viser import transforms as tf

from app.kinematics.line_of_sight import LOS_RADIUS_M, LOS_START_M
from app.scene.sight_blockers import SightBlockers

if TYPE_CHECKING:
    from app.control.cell_controller import CellStep

CLEAR_RGB = (40, 170, 60)
BLOCKED_RGB = (220, 30, 30)
BLOCKER_OPACITY = 0.55
LINE_OPACITY = 0.75  # the camera's optical axis (the zoom axis) shows inside the line
MOVE_TOLERANCE_M = 0.001  # [m] an end that moved less than this is not redrawn
POSE_TOLERANCE = 1e-5  # [m] and rotation-matrix entries: a blocker that moved less stays
ROOT = "/line_of_sight"


def sight_segment(step: CellStep) -> np.ndarray | None:
    """The step's line of sight [m, world] as (2, 3): from ``LOS_START_M`` in front of the
    camera to the tool point; None when the step did not measure it."""
    if not step.los_measured:
        return None
    start = np.asarray(step.camera_position) + LOS_START_M * np.asarray(step.camera_direction)
    return np.stack([start, np.asarray(step.tool_position, dtype=float)])


@dataclass
class _ClientSight:
    """What one browser was last sent."""

    scene: viser.SceneApi
    line: viser.CylinderHandle | None = None
    segment: np.ndarray | None = None
    blocked: bool | None = None
    visible: bool = False
    blockers: dict[str, tuple[viser.MeshHandle, np.ndarray]] = field(default_factory=dict)


class SightLine:
    """The line of sight and its blockers, drawn in the browsers that show them."""

    def __init__(self, blockers: SightBlockers, radius: float = LOS_RADIUS_M) -> None:
        self.shapes = blockers
        self.radius = radius  # [m] drawn half-thickness of the line
        self.segment: np.ndarray | None = None  # [m] world (2, 3), None: nothing to draw
        self.blocked = False
        self.blockers: dict[str, np.ndarray] = {}  # blocking link -> 4×4 world pose
        self.sends = 0  # property updates and nodes sent to browsers, all told
        self._clients: dict[int, _ClientSight] = {}

    # -- browsers --------------------------------------------------------------------------
    def add_client(self, client: viser.ClientHandle) -> None:
        """Draw for ``client`` (its nodes are made on its first :meth:`sync` that shows)."""
        self._clients[client.client_id] = _ClientSight(client.scene)

    def remove_client(self, client_id: int) -> None:
        """Forget a disconnected client."""
        self._clients.pop(client_id, None)

    # -- what to draw ----------------------------------------------------------------------
    def follow(self, step: CellStep) -> None:
        """Take this tick's line of sight and blockers from the control step."""
        self.update(sight_segment(step), step.los_clearance_m <= 0.0, step.los_blockers)

    def update(self, segment: np.ndarray | None, blocked: bool, blockers: Sequence[str]) -> None:
        """The line from ``segment[0]`` to ``segment[1]`` [m, world] (None: none), whether
        something touches it, and the links that do (drawn where the scene has them now)."""
        if segment is None:
            self.segment, self.blocked, self.blockers = None, False, {}
            return
        segment = np.asarray(segment, dtype=float).reshape(2, 3)
        if self.segment is None or np.abs(segment - self.segment).max() >= MOVE_TOLERANCE_M:
            self.segment = segment.copy()
        self.blocked = bool(blocked)
        poses = {}
        for name in blockers:
            pose = self.shapes.pose(name)
            if pose is None or name not in self.shapes.meshes:
                continue
            kept = self.blockers.get(name)
            poses[name] = kept if kept is not None and _same_pose(kept, pose) else pose.copy()
        self.blockers = poses

    # -- sending ---------------------------------------------------------------------------
    def sync(self, client_id: int, shown: bool) -> None:
        """Bring ``client_id``'s nodes to what there is to draw (``shown``) or hide them;
        sends nothing that the browser already has."""
        nodes = self._clients.get(client_id)
        if nodes is None:
            return
        if not shown or self.segment is None:
            self._hide(nodes)
            return
        # The highlights first, the line's colour last: whoever sees the colour change
        # (a browser, a test reading the handles) sees the highlights that go with it.
        for name in [n for n in nodes.blockers if n not in self.blockers]:
            nodes.blockers.pop(name)[0].remove()
            self.sends += 1
        for name, pose in self.blockers.items():
            drawn = nodes.blockers.get(name)
            if drawn is None:
                mesh = self.shapes.meshes[name]
                handle = nodes.scene.add_mesh_simple(
                    f"{ROOT}/blockers/{name}",
                    mesh.vertices,
                    mesh.faces,
                    color=BLOCKED_RGB,
                    opacity=BLOCKER_OPACITY,
                    cast_shadow=False,
                    receive_shadow=False,
                    wxyz=tf.SO3.from_matrix(pose[:3, :3]).wxyz,
                    position=pose[:3, 3],
                )
                nodes.blockers[name] = (handle, pose)
                self.sends += 1
            elif drawn[1] is not pose:
                drawn[0].wxyz = tf.SO3.from_matrix(pose[:3, :3]).wxyz
                drawn[0].position = pose[:3, 3]
                nodes.blockers[name] = (drawn[0], pose)
                self.sends += 1
        colour = BLOCKED_RGB if self.blocked else CLEAR_RGB
        if nodes.line is None:
            nodes.line = nodes.scene.add_cylinder(
                f"{ROOT}/line",
                radius=self.radius,
                height=1.0,
                color=colour,
                radial_segments=12,
                opacity=LINE_OPACITY,
                cast_shadow=False,
                receive_shadow=False,
            )
            nodes.segment = None
            self.sends += 1
        if nodes.segment is not self.segment:
            self._place(nodes.line, self.segment)
        if nodes.blocked is not None and nodes.blocked != self.blocked:
            nodes.line.color = colour
            self.sends += 1
        if not nodes.visible:
            nodes.line.visible = True
            self.sends += 1
        nodes.segment, nodes.blocked, nodes.visible = self.segment, self.blocked, True

    def _place(self, line: viser.CylinderHandle, segment: np.ndarray) -> None:
        """Stretch the cylinder (its axis is its local z) from ``segment[0]`` to ``[1]``."""
        axis = segment[1] - segment[0]
        length = float(np.linalg.norm(axis))
        direction = axis / length if length > 1e-9 else np.array([0.0, 0.0, 1.0])
        line.wxyz = _wxyz_from_z(direction)
        line.position = 0.5 * (segment[0] + segment[1])
        line.height = max(length, 1e-6)
        self.sends += 3

    def _hide(self, nodes: _ClientSight) -> None:
        if nodes.line is not None and nodes.visible:
            nodes.line.visible = False
            self.sends += 1
        nodes.visible = False
        for handle, _ in nodes.blockers.values():
            handle.remove()
            self.sends += 1
        nodes.blockers.clear()

    # -- for tests and figures -------------------------------------------------------------
    def drawn_in(self, client_id: int) -> tuple[viser.CylinderHandle | None, dict[str, viser.MeshHandle]]:
        """The line (a cylinder; None before the first draw) and the blocker highlights
        shown in a browser (by link name); the line's ``visible`` tells whether it is shown."""
        nodes = self._clients.get(client_id)
        if nodes is None:
            return None, {}
        return nodes.line, {name: handle for name, (handle, _) in nodes.blockers.items()}


def _wxyz_from_z(direction: np.ndarray) -> np.ndarray:
    """The quaternion (w, x, y, z) of the shortest rotation taking +z onto ``direction``."""
    v = np.cross((0.0, 0.0, 1.0), direction)
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0] if direction[2] > 0.0 else [0.0, 1.0, 0.0, 0.0])
    return tf.SO3.exp(v / s * math.atan2(s, float(direction[2]))).wxyz


def _same_pose(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.abs(a[:3, :4] - b[:3, :4]).max() < POSE_TOLERANCE)
