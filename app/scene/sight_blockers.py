"""The bodies that can block the camera's line of sight, as meshes to highlight them.

The line of sight (:mod:`app.kinematics.line_of_sight`) names the bodies it touches by
their link names: links of the GR (gantry, arm, tool changer) and of the process
structure. This module turns each such link's ``<collision>`` elements, read from the same
URDFs the scene draws, into one mesh in the link's frame, grown by
:data:`HIGHLIGHT_PAD_M` so that it shows around the drawn body, and gives the link's world
pose: the GR's from its drawn joints (:class:`~app.scene.robot_views.RobotView`), the
structure's once from its base placement.
"""

from __future__ import annotations

from pathlib import Path
from typing import cast

import numpy as np
import trimesh
import yourdfpy

from app.kinematics.cell_description import Placement
from app.scene.robot_views import RobotView, load_urdf, placement_matrix

HIGHLIGHT_PAD_M = 0.008  # [m] a highlight is this much larger than the collision shape
CYLINDER_SECTIONS = 24


def collision_mesh(link: yourdfpy.Link, pad: float = HIGHLIGHT_PAD_M) -> trimesh.Trimesh | None:
    """The link's collision shapes grown by ``pad`` [m], in the link's frame, as one mesh;
    None when it has no box, cylinder or sphere to draw."""
    parts = []
    for collision in link.collisions:
        geometry = collision.geometry
        if geometry.box is not None:
            part = trimesh.creation.box(extents=np.asarray(geometry.box.size) + 2.0 * pad)
        elif geometry.cylinder is not None:
            part = trimesh.creation.cylinder(
                radius=geometry.cylinder.radius + pad,
                height=geometry.cylinder.length + 2.0 * pad,
                sections=CYLINDER_SECTIONS,
            )
        elif geometry.sphere is not None:
            part = trimesh.creation.icosphere(subdivisions=2, radius=geometry.sphere.radius + pad)
        else:  # a mesh file: the cell's URDFs have none (they are built from primitives)
            continue
        if collision.origin is not None:
            part.apply_transform(np.asarray(collision.origin, dtype=float))
        parts.append(part)
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else cast(trimesh.Trimesh, trimesh.util.concatenate(parts))


class SightBlockers:
    """Highlight meshes and world poses of the GR's and the structure's links, by name."""

    def __init__(self, gr: RobotView, structure_urdf: Path, structure_base: Placement) -> None:
        self.gr = gr
        self.meshes: dict[str, trimesh.Trimesh] = {}  # link name -> mesh in the link frame
        self._static: dict[str, np.ndarray] = {}  # structure link -> 4×4 world pose
        self._gr_links: set[str] = set()
        for name, link in gr.urdf.link_map.items():
            mesh = collision_mesh(link)
            if mesh is not None:
                self.meshes[name] = mesh
                self._gr_links.add(name)
        structure = load_urdf(structure_urdf)
        world_from_base = placement_matrix(structure_base)
        for name, link in structure.link_map.items():
            mesh = collision_mesh(link)
            if mesh is not None and name not in self.meshes:
                self.meshes[name] = mesh
                self._static[name] = world_from_base @ structure.get_transform(name)

    def pose(self, name: str) -> np.ndarray | None:
        """4×4 world pose of link ``name`` as drawn now; None for a body it does not know."""
        if name in self._gr_links:
            return self.gr.world_transform(name)
        return self._static.get(name)
