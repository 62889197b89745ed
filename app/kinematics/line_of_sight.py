"""Whether the camera sees the GR's tool point: its field of view and a clear line of sight.

Definitions (issue 14, so that figures compare):

- the tool point is **in view** when it lies inside the camera's field of view: in the
  ``camera`` frame (OpenCV-like: +z the optical axis, +x right, +y down in the image),
  z > 0, |x| ≤ z tan(h/2) and |y| ≤ z tan(v/2), with the horizontal field of view h = 60°
  and the 4:3 image of the scene's camera (v = 2 atan(tan(h/2) / (4/3)) ≈ 47°);
- the **line of sight** is a capsule of radius 1 cm from 2 cm in front of the camera to
  the tool point; its **clearance** is the least coal distance between it and every body
  of the GR (gantry, links, tool changer) and of the process structure, the carried tool's
  own body excluded (it ends at the tool point), negative or zero when it touches one;
- the tool is **visible** when it is in view and the clearance is positive.

Each tick the capsule is placed anew between the two points. As in
:class:`~app.kinematics.distances.DistanceQuery`, bodies are first bounded from below
cheaply and conservatively (a moving body by its bounding sphere against the segment, a
body fixed to the world by its world box against boxes around pieces of the segment, a
set kept while the segment moves less than 5 cm); coal is asked only about those that may
be nearer than the cut-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np

from app.kinematics.cell_model import CellModel
from app.kinematics.configuration import CellConfiguration

CAMERA_HFOV_DEG = 60.0  # horizontal field of view of the camera platform's camera [deg]
CAMERA_ASPECT = 4.0 / 3.0  # image width / height
LOS_RADIUS_M = 0.01  # radius of the line-of-sight capsule [m]
LOS_START_M = 0.02  # the capsule starts this far in front of the camera, on its axis [m]
_PIECES = 4  # pieces of the segment boxed separately for the cull of static bodies
_STATIC_SLACK = 0.05  # [m] the static bodies' cull is redone when an end moved this far


@dataclass(frozen=True)
class SightContact:
    """The capsule near one body: coal's witness points and the direction that opens the gap."""

    body: str  # link name of the body
    geometry: int  # geometry-object index in the cell model
    joint: int  # pinocchio joint carrying the body (0: fixed to the world)
    distance: float  # [m], negative when the capsule penetrates the body
    point_sight: np.ndarray  # [m] world, witness on the capsule's surface
    point_body: np.ndarray  # [m] world, witness on the body
    normal: np.ndarray  # unit, world: moving the capsule along it opens the gap
    fraction: float  # where along the segment: 0 at the camera-side end, 1 at the tool point


@dataclass(frozen=True)
class Visibility:
    """Whether the tool point is seen this tick, and what is nearest to the line of sight."""

    visible: bool
    in_view: bool  # inside the field of view, whatever is in between
    clearance: float  # [m] least capsule distance (the cut-off when nothing is nearer)
    blockers: tuple[str, ...]  # bodies the capsule touches, nearest first
    start: np.ndarray  # [m] world, the capsule's camera-side end
    end: np.ndarray  # [m] world, the tool point
    contacts: tuple[SightContact, ...]  # bodies nearer than the cut-off, nearest first

    @property
    def nearest(self) -> SightContact | None:
        """The nearest body's contact, None when nothing is within the cut-off."""
        return self.contacts[0] if self.contacts else None


def in_field_of_view(
    point_camera: np.ndarray, hfov_deg: float = CAMERA_HFOV_DEG, aspect: float = CAMERA_ASPECT
) -> bool:
    """Whether ``point_camera`` [m, camera frame: +z optical axis] is inside the view."""
    x, y, z = (float(v) for v in point_camera)
    half_width = math.tan(math.radians(hfov_deg) / 2.0)
    return z > 0.0 and abs(x) <= z * half_width and abs(y) <= z * half_width / aspect


def _frame_along(axis: np.ndarray) -> np.ndarray:
    """A rotation whose z column is the unit vector ``axis`` (Frisvad's basis, 2012)."""
    x, y, z = axis.tolist()
    if z < -0.9999999:
        return np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    a = 1.0 / (1.0 + z)
    b = -x * y * a
    return np.array([[1.0 - x * x * a, b, x], [b, 1.0 - y * y * a, y], [-x, -y, z]])


class LineOfSightQuery:
    """Visibility of the GR's tool point from the FR's camera, for one :class:`CellModel`."""

    def __init__(
        self,
        cell: CellModel,
        radius: float = LOS_RADIUS_M,
        start_offset: float = LOS_START_M,
        hfov_deg: float = CAMERA_HFOV_DEG,
        aspect: float = CAMERA_ASPECT,
    ) -> None:
        self.cell = cell
        self.radius = radius  # [m]
        self.start_offset = start_offset  # [m]
        self.hfov_deg = hfov_deg  # [deg]
        self.aspect = aspect
        tools = set(cell.tool_geometry.values())  # the carried tool and those on the rack
        chosen = [k for k in (*cell.gr_geometry, *cell.structure_geometry) if k not in tools]
        objects = cell.geometry.geometryObjects
        frames = cell.model.frames
        self._index = np.array(chosen, dtype=int)
        self._shapes = [objects[k].geometry for k in chosen]
        self._names = [frames[objects[k].parentFrame].name for k in chosen]
        self._joints = [int(objects[k].parentJoint) for k in chosen]
        self._transforms = [coal.Transform3s() for _ in chosen]
        static = np.array([j == 0 for j in self._joints])
        self._moving = np.flatnonzero(~static)
        self._static = np.flatnonzero(static)
        self._radius = np.empty(len(chosen))
        self._box_min = np.empty((len(self._static), 3))
        self._box_max = np.empty((len(self._static), 3))
        for n, k in enumerate(chosen):
            shape = objects[k].geometry
            shape.computeLocalAABB()
            if np.linalg.norm(shape.aabb_center) > 1e-9:
                raise ValueError(f"geometry {objects[k].name!r} is not centred on its frame")
            self._radius[n] = shape.aabb_radius
        for row, static_n in enumerate(self._static):
            placement = objects[int(self._index[static_n])].placement
            self._transforms[n] = coal.Transform3s(placement.rotation, placement.translation)
            local = self._shapes[n].aabb_local
            corners = np.array(np.meshgrid(*zip(local.min_, local.max_, strict=True))).reshape(3, -1)
            world = placement.rotation @ corners + placement.translation[:, None]
            self._box_min[row], self._box_max[row] = world.min(axis=1), world.max(axis=1)
        self._fractions = np.linspace(0.0, 1.0, _PIECES + 1)[:, None]
        self._centres = np.empty((len(self._moving), 3))
        self._views: list[np.ndarray] = []
        self._views_of: object = None  # the geometry data the views belong to
        self._static_near: list[int] = []
        self._static_key: tuple[np.ndarray, np.ndarray, float] | None = None  # start, end, reach
        self._capsule = coal.Capsule(radius, 1.0)
        self._capsule_transform = coal.Transform3s()
        self._request = coal.DistanceRequest()
        self._result = coal.DistanceResult()

    @property
    def body_names(self) -> tuple[str, ...]:
        """The link names of the bodies that can block the line of sight."""
        return tuple(self._names)

    def segment(self, configuration: CellConfiguration) -> tuple[np.ndarray, np.ndarray]:
        """The capsule's axis [m, world]: from in front of the camera to the tool point."""
        camera = configuration.frame_pose(self.cell.camera_frame)
        start = camera.translation + self.start_offset * camera.rotation[:, 2]
        return start, configuration.frame_position(self.cell.tool_frame)

    def measure(self, configuration: CellConfiguration, cutoff: float = 0.25) -> Visibility:
        """Field of view and line of sight in ``configuration``; bodies farther than
        ``cutoff`` [m] from the capsule are not measured (the clearance is then ``cutoff``)."""
        camera = configuration.frame_pose(self.cell.camera_frame)
        rotation, origin = camera.rotation, camera.translation
        end = configuration.frame_position(self.cell.tool_frame)
        in_view = in_field_of_view(rotation.T @ (end - origin), self.hfov_deg, self.aspect)
        start = origin + self.start_offset * rotation[:, 2]
        contacts = self._contacts(configuration, start, end, cutoff)
        clearance = contacts[0].distance if contacts else cutoff
        blockers = tuple(c.body for c in contacts if c.distance <= 0.0)
        return Visibility(in_view and clearance > 0.0, in_view, clearance, blockers, start, end, contacts)

    def _moving_centres(self, configuration: CellConfiguration) -> np.ndarray:
        """World centres [m] of the moving bodies, (k, 3)."""
        data = configuration.geometry_data
        if self._views_of is not data:
            # As in DistanceQuery: pinocchio's translations are views into ``data``, which
            # update() rewrites in place; read once, they stay current while it lives.
            self._views = [data.oMg[int(self._index[n])].translation for n in self._moving]
            self._views_of = data
        self._centres[:] = self._views
        return self._centres

    def _candidates(
        self, configuration: CellConfiguration, start: np.ndarray, axis: np.ndarray, cutoff: float
    ) -> list[int]:
        """Bodies that may be nearer than ``cutoff`` [m] to the capsule (a superset)."""
        reach = cutoff + self.radius
        centres = self._moving_centres(configuration)
        rel = centres - start
        along = np.minimum(np.maximum(rel @ axis / max(float(axis @ axis), 1e-18), 0.0), 1.0)
        gap = rel - np.outer(along, axis)
        near = np.einsum("ij,ij->i", gap, gap) < (reach + self._radius[self._moving]) ** 2
        return [*self._moving[near].tolist(), *self._static_candidates(start, axis, reach)]

    def _static_candidates(self, start: np.ndarray, axis: np.ndarray, reach: float) -> list[int]:
        """Static bodies whose world box is within ``reach`` [m] of a piece of the segment.

        Found with ``reach`` + ``_STATIC_SLACK`` and kept while neither end has moved more
        than the slack since: every point of the segment then moved less (a convex
        combination of the ends), so no body outside the set can have come within reach.
        """
        end = start + axis
        key = self._static_key
        if key is not None and key[2] == reach:
            moved_start, moved_end = start - key[0], end - key[1]
            if max(moved_start @ moved_start, moved_end @ moved_end) < _STATIC_SLACK**2:
                return self._static_near
        ends = start + self._fractions * axis
        low = np.minimum(ends[:-1], ends[1:])[:, None, :]  # (pieces, 1, 3)
        high = np.maximum(ends[:-1], ends[1:])[:, None, :]
        gaps = np.maximum(np.maximum(self._box_min - high, low - self._box_max), 0.0)
        box_gap2 = np.einsum("pbk,pbk->pb", gaps, gaps).min(axis=0)
        self._static_near = self._static[box_gap2 < (reach + _STATIC_SLACK) ** 2].tolist()
        self._static_key = (start.copy(), end.copy(), reach)
        return self._static_near

    def _contacts(
        self, configuration: CellConfiguration, start: np.ndarray, end: np.ndarray, cutoff: float
    ) -> tuple[SightContact, ...]:
        axis = end - start
        candidates = self._candidates(configuration, start, axis, cutoff)
        if not candidates:
            return ()
        length = math.sqrt(float(axis @ axis))
        direction = axis / length if length > 1e-9 else np.array([0.0, 0.0, 1.0])
        self._capsule.halfLength = 0.5 * length
        self._capsule.computeLocalAABB()
        self._capsule_transform.setRotation(_frame_along(direction))
        self._capsule_transform.setTranslation(0.5 * (start + end))
        data, found = configuration.geometry_data, []
        for n in candidates:
            if self._joints[n] != 0:
                placement = data.oMg[int(self._index[n])]
                self._transforms[n].setRotation(placement.rotation)
                self._transforms[n].setTranslation(placement.translation)
            self._result.clear()
            distance = coal.distance(
                self._capsule,
                self._capsule_transform,
                self._shapes[n],
                self._transforms[n],
                self._request,
                self._result,
            )
            if distance >= cutoff:
                continue
            point_sight = np.array(self._result.getNearestPoint1())
            along = float((point_sight - start) @ direction) / length if length > 1e-9 else 0.0
            found.append(
                SightContact(
                    self._names[n],
                    int(self._index[n]),
                    self._joints[n],
                    float(distance),
                    point_sight,
                    np.array(self._result.getNearestPoint2()),
                    -np.array(self._result.normal),
                    min(1.0, max(0.0, along)),
                )
            )
        found.sort(key=lambda c: c.distance)
        return tuple(found)
