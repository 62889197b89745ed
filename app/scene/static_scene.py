"""The parts of the scene that never move: floor, process structure, work volume, A/B/C."""

from __future__ import annotations

import viser

from app.kinematics.cell_description import CellDescription
from app.scene.robot_views import add_structure

LOCATION_RGB = (120, 40, 160)


def add_static_scene(server: viser.ViserServer, description: CellDescription) -> None:
    """Floor grid, the structure from its URDF and labelled markers at locations A, B, C."""
    server.scene.add_grid(
        "/floor", width=6.0, height=6.0, cell_size=0.5, section_size=1.0, position=(1.2, 0.0, 0.0)
    )
    add_structure(server, description.structure_urdf, description.structure_base)
    for name, location in description.locations.items():
        server.scene.add_icosphere(
            f"/locations/{name}/marker",
            radius=0.015,
            color=LOCATION_RGB,
            position=location.position,
            cast_shadow=False,
        )
        server.scene.add_label(
            f"/locations/{name}/label",
            location.label,
            position=location.position,
            anchor="bottom-left",
        )


def set_overview_camera(server: viser.ViserServer, description: CellDescription) -> None:
    """Start new clients looking at the work volume from the front left, above the FR,
    close enough to read the field and with both robots in view."""
    low, high = description.work_volume_min, description.work_volume_max
    centre = tuple(0.5 * (a + b) for a, b in zip(low, high, strict=True))
    server.initial_camera.look_at = (centre[0] - 0.3, centre[1], centre[2])
    server.initial_camera.position = (centre[0] + 0.6, centre[1] - 3.0, centre[2] + 1.3)
