"""Minimum distances between cell bodies, from the URDF collision geometry with coal.

Pairs are registered once by :class:`CellModel`: FR×GR, FR×structure and GR×structure.
A query first bounds each pair from below, cheaply and conservatively: a moving body by
its bounding sphere (coal's local AABB radius), a body fixed to the world by its world
AABB; it asks coal (``pinocchio.computeDistance``) only for pairs that may be within the
cut-off distance. The others cannot matter to any collision level, and skipping them
keeps one query far below the control period.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from app.kinematics.cell_model import CellModel
from app.kinematics.configuration import CellConfiguration
from app.kinematics.errors import KinematicsError


@dataclass(frozen=True)
class Proximity:
    """One near pair: ``point_a`` on body ``a`` (of the robot asked about), ``point_b`` on ``b``."""

    group: str
    a: str  # geometry name of the first body
    b: str
    a_joint: int  # pinocchio joint carrying body a (0 for the world)
    b_joint: int
    distance: float  # [m], negative when penetrating
    point_a: np.ndarray  # [m], world
    point_b: np.ndarray  # [m], world
    normal: np.ndarray  # unit, world: moving a along it opens the gap (also when penetrating)


@dataclass(frozen=True)
class _Cull:
    """The pairs of one selection, split by whether the second body is static.

    ``*_pairs`` index the query's pair arrays; ``limits`` holds each pair's cut-off [m]
    by that index; ``*_reach2`` [m²] is the squared centre distance (sphere to box, or
    sphere to sphere) under which the pair may be nearer than its cut-off.
    """

    limits: np.ndarray
    static_pairs: np.ndarray
    static_first: np.ndarray
    box_min: np.ndarray
    box_max: np.ndarray
    static_reach2: np.ndarray
    moving_pairs: np.ndarray
    moving_first: np.ndarray
    moving_second: np.ndarray
    moving_reach2: np.ndarray


class DistanceQuery:
    """Near pairs between groups of bodies, for one :class:`CellModel`."""

    def __init__(self, cell: CellModel) -> None:
        self.cell = cell
        geometry = cell.geometry
        objects = geometry.geometryObjects
        self._radius = np.empty(len(objects))
        for k, obj in enumerate(objects):
            obj.geometry.computeLocalAABB()
            # Boxes, cylinders and spheres are centred on their own frame, so the bounding
            # sphere is centred on the geometry placement; check that for any other shape.
            if np.linalg.norm(obj.geometry.aabb_center) > 1e-9:
                raise ValueError(f"geometry {obj.name!r} is not centred on its frame")
            self._radius[k] = obj.geometry.aabb_radius
        self._names = [obj.name for obj in objects]
        self._joints = [obj.parentJoint for obj in objects]
        # Bodies on the world (joint 0) never move: their centres and boxes are read once.
        self._moving = [k for k, joint in enumerate(self._joints) if joint != 0]
        self._static = np.array([joint == 0 for joint in self._joints])
        self._centres = np.array([obj.placement.translation for obj in objects])
        self._box_min = np.full((len(objects), 3), -np.inf)
        self._box_max = np.full((len(objects), 3), np.inf)
        for k in map(int, np.flatnonzero(self._static)):
            local = objects[k].geometry.aabb_local
            corners = np.array(np.meshgrid(*zip(local.min_, local.max_, strict=True))).reshape(3, -1)
            world = objects[k].placement.rotation @ corners + objects[k].placement.translation[:, None]
            self._box_min[k], self._box_max[k] = world.min(axis=1), world.max(axis=1)
        pairs = [(g, *pair) for g, group_pairs in cell.pairs.items() for pair in group_pairs]
        self._group = np.array([g for g, *_ in pairs])
        self._pair_id = np.array([p for _, p, _, _ in pairs], dtype=int)
        self._first = np.array([i for _, _, i, _ in pairs], dtype=int)
        self._second = np.array([j for _, _, _, j in pairs], dtype=int)
        # pinocchio stores a pair with its smaller index first; coal's points follow that.
        pair_list = geometry.collisionPairs
        self._swapped = np.array(
            [pair_list[int(p)].first != i for p, i in zip(self._pair_id, self._first, strict=True)]
        )
        # Per pair, what a found pair reports, as plain Python values (read in the hot loop).
        self._pair_facts = [
            (str(g), int(p), self._names[i], self._names[j], self._joints[i], self._joints[j], bool(w))
            for g, p, i, j, w in zip(
                self._group, self._pair_id, self._first, self._second, self._swapped, strict=True
            )
        ]
        self._selections: dict[tuple, _Cull] = {}
        self._views: list[np.ndarray] = []  # translations of the moving bodies (see below)
        self._views_of: object = None  # the geometry data they belong to

    def _selection(
        self,
        groups: tuple[str, ...],
        cutoff: float | Mapping[str, float],
        exclude: frozenset[int],
    ) -> _Cull:
        """The cull of ``groups``' pairs without ``exclude``d bodies (cached)."""
        cutoffs = cutoff if isinstance(cutoff, Mapping) else {g: float(cutoff) for g in groups}
        key = (groups, tuple(sorted(cutoffs.items())), exclude)
        if key not in self._selections:
            unknown = set(groups) - set(self.cell.pairs)
            if unknown:
                raise KinematicsError(
                    f"unknown pair groups {sorted(unknown)}; available: {sorted(self.cell.pairs)}"
                )
            excluded = np.isin(self._first, list(exclude)) | np.isin(self._second, list(exclude))
            chosen = np.flatnonzero(np.isin(self._group, groups) & ~excluded)
            limits = np.full(len(self._group), np.nan)  # only the chosen pairs' are read
            limits[chosen] = [cutoffs[str(g)] for g in self._group[chosen]]
            self._selections[key] = self._cull(chosen, limits)
        return self._selections[key]

    def _cull(self, chosen: np.ndarray, limits: np.ndarray) -> _Cull:
        """Split ``chosen`` pairs by whether their second body is static, with the squared
        centre distance under which each may be nearer than its cut-off."""
        first, second = self._first[chosen], self._second[chosen]
        static = self._static[second]
        reach_static = limits[chosen] + self._radius[first]  # sphere to box
        reach_moving = reach_static + self._radius[second]  # sphere to sphere
        return _Cull(
            limits=limits,
            static_pairs=chosen[static],
            static_first=first[static],
            box_min=self._box_min[second[static]],
            box_max=self._box_max[second[static]],
            static_reach2=np.maximum(reach_static[static], 0.0) ** 2,
            moving_pairs=chosen[~static],
            moving_first=first[~static],
            moving_second=second[~static],
            moving_reach2=np.maximum(reach_moving[~static], 0.0) ** 2,
        )

    def _update_centres(self, configuration: CellConfiguration) -> np.ndarray:
        data = configuration.geometry_data
        if self._views_of is not data:
            # pinocchio's translations are views of the placements inside ``data``, which
            # update() rewrites in place: read once, they stay current. ``data`` is kept
            # referenced with them, so that they can never outlive it.
            self._views = [data.oMg[k].translation for k in self._moving]
            self._views_of = data
        self._centres[self._moving] = self._views
        return self._centres

    def near_pairs(
        self,
        configuration: CellConfiguration,
        groups: tuple[str, ...],
        cutoff: float | Mapping[str, float],
        exclude: frozenset[int] = frozenset(),
    ) -> list[Proximity]:
        """Pairs of ``groups`` closer than ``cutoff`` [m] (exact coal distances), nearest first.

        ``cutoff`` is one distance or one per group. Geometry indices in ``exclude`` (tools
        not carried) are skipped.
        """
        cull = self._selection(groups, cutoff, exclude)
        centres = self._update_centres(configuration)
        # Sphere to the world box of a static second body, or sphere to sphere; compared
        # squared, so that only the few pairs within reach cost a square root (in coal).
        centre_a = centres[cull.static_first]
        gap = centre_a - np.minimum(np.maximum(centre_a, cull.box_min), cull.box_max)
        near_static = np.einsum("ij,ij->i", gap, gap) < cull.static_reach2
        gap = centres[cull.moving_first] - centres[cull.moving_second]
        near_moving = np.einsum("ij,ij->i", gap, gap) < cull.moving_reach2
        candidates = [*cull.static_pairs[near_static].tolist(), *cull.moving_pairs[near_moving].tolist()]
        found: list[Proximity] = []
        geometry, data = self.cell.geometry, configuration.geometry_data
        limits = cull.limits
        for index in candidates:
            group, pair, name_a, name_b, joint_a, joint_b, swapped = self._pair_facts[index]
            result = pin.computeDistance(geometry, data, pair)
            distance = result.min_distance
            if distance >= limits[index]:
                continue
            point_1 = np.array(result.getNearestPoint1())
            point_2 = np.array(result.getNearestPoint2())
            normal = np.array(result.normal)  # from the pair's first body to its second
            if swapped:
                point_1, point_2, normal = point_2, point_1, -normal
            found.append(
                Proximity(group, name_a, name_b, joint_a, joint_b, distance, point_1, point_2, -normal)
            )
        found.sort(key=lambda p: p.distance)
        return found

    def min_distance(
        self,
        configuration: CellConfiguration,
        groups: tuple[str, ...],
        exclude: frozenset[int] = frozenset(),
        cutoff: float = 10.0,
    ) -> float:
        """Smallest distance [m] over ``groups`` (``cutoff`` if nothing is nearer)."""
        near = self.near_pairs(configuration, groups, cutoff, exclude)
        return near[0].distance if near else cutoff
