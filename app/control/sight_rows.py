"""The line of sight's clearance rate, split into the FR's row and the GR's feed-forward.

The capsule runs from a point 2 cm in front of the camera (carried by the FR) to the tool
point (carried by the GR). At coal's witness point, a fraction s along the segment, the
capsule moves at (1 − s) v_start + s v_tool, and the body's witness point at v_body (zero
for the structure). With n the unit normal that opens the gap (envelope theorem, as for
the collision distances):

    ċ = (1 − s) nᵀ J_start q̇_FR + nᵀ (s v_tool − v_body),

where J_start is the point Jacobian of the capsule's camera-side end over the FR's joints
and the second term comes from the GR's velocity, commanded earlier in the same tick
(feed-forward).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.kinematics.cell_model import CellModel
from app.kinematics.configuration import CellConfiguration
from app.kinematics.line_of_sight import Visibility


@dataclass(frozen=True)
class SightRow:
    """Clearance ``c`` [m] of one body and ``ċ = row · q̇_FR + feed_forward``."""

    body: str
    clearance: float  # [m]
    row: np.ndarray  # (6,) [m/rad]: (1 − s) nᵀ J_start
    feed_forward: float  # [m/s]: the GR's share of ċ this tick


def sight_rows(
    configuration: CellConfiguration,
    cell: CellModel,
    visibility: Visibility,
    gr_velocity: np.ndarray,
    tool_velocity: np.ndarray,
    within: float,
) -> list[SightRow]:
    """One row per body nearer than ``within`` [m] to the line of sight, nearest first.

    ``gr_velocity`` [m/s, rad/s] is the GR's command this tick and ``tool_velocity``
    [m/s, world] the tool point's velocity it gives.
    """
    near = []
    for contact in visibility.contacts:
        if contact.distance >= within:
            break  # contacts are sorted, nearest first
        near.append(contact)
    if not near:
        return []
    camera_joint = cell.model.frames[cell.camera_frame].parentJoint
    normals = np.array([contact.normal for contact in near])
    # nᵀ J of the line's start (the camera) for each normal, and of each body's point on
    # the GR (structure bodies, joint 0, never move: their rows are zero).
    start_rows = configuration.distance_rows(
        np.full(len(near), camera_joint), np.tile(visibility.start, (len(near), 1)), normals, cell.fr
    )
    body_rows = configuration.distance_rows(
        np.array([contact.joint for contact in near]),
        np.array([contact.point_body for contact in near]),
        normals,
        cell.gr,
    )
    body_rates = body_rows @ gr_velocity  # nᵀ (velocity of each body's point) [m/s]
    tool_rates = normals @ tool_velocity
    return [
        SightRow(
            contact.body,
            contact.distance,
            (1.0 - contact.fraction) * start_rows[k],
            float(contact.fraction * tool_rates[k] - body_rates[k]),
        )
        for k, contact in enumerate(near)
    ]
