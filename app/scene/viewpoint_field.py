"""The learned viewpoint field sampled on the field grid: where the camera would look from.

The viewpoint networks of a key give, at a place p, the offsets (Δaz, Δel) [rad] of the
direction from the target point to the camera, relative to the nominal view
(:mod:`app.control.viewpoint_task`: the azimuth about the world z axis, the elevation above
the horizontal). The nominal view depends on the path the tool took (no place has its own
direction), so the scene draws the offsets against one reference that every grid point
shares: the **nominal camera position** at the tick the picture is computed, the FR camera's
position turned back about the target point by the offset (α, β) the controller applied then
(``CellStep.viewpoint_offset``), i.e. where today's controller, without the viewpoint task,
would hold the camera.

At each grid point p the *reference direction* w₀ is the unit vector from p toward that
nominal camera position, with azimuth az₀ and elevation el₀; the *learned direction* w is
the unit vector of azimuth az₀ + Δaz(p) and elevation el₀ + Δel(p) (held within ±90°):
where, seen from p, the camera would sit. Points whose offset magnitude
‖(Δaz, Δel)‖ reaches :data:`DRAW_THRESHOLD_RAD` (1°) are drawn, so an untaught or
zoom-only memory draws nothing; the colour reads that magnitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from app.control.viewpoint_task import direction_angles
from app.learning.preference_networks import PreferenceNetworks

DRAW_THRESHOLD_RAD = math.radians(1.0)  # [rad] points with a smaller ‖offset‖ are not drawn
LIMIT_STEP_DEG = 5.0  # [deg] the colour scale's limit is a multiple of this
MIN_LIMIT_DEG = 10.0  # [deg] narrowest scale, so small offsets do not look saturated
SMALL_RGB = (95, 100, 115)  # slate: a small learned turn
LARGE_RGB = (200, 30, 170)  # magenta: a turn at the scale's limit


def unit_directions(azimuth: np.ndarray, elevation: np.ndarray) -> np.ndarray:
    """Unit vectors (N, 3) of azimuths and elevations [rad] (world axes, z up)."""
    az, el = np.asarray(azimuth, dtype=float), np.asarray(elevation, dtype=float)
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)


def nominal_camera(
    camera_position: np.ndarray, target: np.ndarray, applied_offset: tuple[float, float]
) -> np.ndarray:
    """Where the camera would be without the applied viewpoint offset (α, β) [rad]: its
    position turned back about ``target`` at the same distance [m, world]."""
    camera, target = np.asarray(camera_position, float), np.asarray(target, float)
    azimuth, elevation = direction_angles(camera, target)
    distance = float(np.linalg.norm(camera - target))
    back = unit_directions(np.array(azimuth - applied_offset[0]), np.array(elevation - applied_offset[1]))
    return target + distance * back


@dataclass(frozen=True)
class ViewpointSample:
    """The viewpoint field at the grid points worth drawing."""

    points: np.ndarray  # (M, 3) [m] world
    offsets: np.ndarray  # (M, 2) [rad] learned (Δaz, Δel)
    references: np.ndarray  # (M, 3) unit w₀, from each point toward the nominal camera
    directions: np.ndarray  # (M, 3) unit w, from each point toward the learned camera side
    peak: float  # [rad] largest ‖offset‖ over the whole grid
    reference_camera: np.ndarray  # (3,) [m] the nominal camera position used


def sample_viewpoint(
    points: np.ndarray,
    networks: PreferenceNetworks,
    reference_camera: np.ndarray,
    threshold: float = DRAW_THRESHOLD_RAD,
) -> ViewpointSample:
    """The learned directions at ``points`` (N, 3) [m], against ``reference_camera``."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    reference_camera = np.asarray(reference_camera, dtype=float).reshape(3)
    offsets = np.zeros((points.shape[0], 2))
    for column, net in enumerate((networks.azimuth, networks.elevation)):
        if net is not None and net.n_units and points.shape[0]:
            offsets[:, column] = net.predict_many(points)
    magnitude = np.hypot(offsets[:, 0], offsets[:, 1])
    peak = float(magnitude.max()) if magnitude.size else 0.0
    shown = magnitude >= threshold
    points, offsets = points[shown], offsets[shown]
    towards = reference_camera - points
    towards /= np.maximum(np.linalg.norm(towards, axis=1, keepdims=True), 1e-9)
    az0 = np.arctan2(towards[:, 1], towards[:, 0])
    el0 = np.arcsin(np.clip(towards[:, 2], -1.0, 1.0))
    learned = unit_directions(az0 + offsets[:, 0], np.clip(el0 + offsets[:, 1], -math.pi / 2, math.pi / 2))
    return ViewpointSample(points, offsets, towards, learned, peak, reference_camera)


def offset_limit(peak: float) -> float:
    """The colour scale's limit [rad]: ``peak`` rounded up to :data:`LIMIT_STEP_DEG`,
    at least :data:`MIN_LIMIT_DEG`."""
    degrees = max(math.degrees(peak), MIN_LIMIT_DEG)
    return math.radians(LIMIT_STEP_DEG * math.ceil(degrees / LIMIT_STEP_DEG - 1e-9))


def magnitude_colours(offsets: np.ndarray, limit: float) -> np.ndarray:
    """RGB colours (M, 3) uint8 of the offsets' magnitudes (M, 2) [rad] on [0, limit]."""
    if not limit > 0.0:
        raise ValueError(f"limit must be > 0, got {limit!r}")
    offsets = np.asarray(offsets, dtype=float).reshape(-1, 2)
    t = np.clip(np.hypot(offsets[:, 0], offsets[:, 1]) / limit, 0.0, 1.0)[:, None]
    small, large = np.asarray(SMALL_RGB, float), np.asarray(LARGE_RGB, float)
    return np.rint(small + t * (large - small)).astype(np.uint8)


def viewpoint_legend_html(limit: float | None) -> str:
    """The legend line: the colour bar from 0 to ``limit`` [rad] (None: nothing learned)."""
    if limit is None:
        return (
            '<div style="font-size:0.8em;padding:0 0.5em">learned viewpoint: none '
            "(no viewpoint offset above 1°)</div>"
        )
    gradient = f"linear-gradient(to right, rgb{SMALL_RGB}, rgb{LARGE_RGB})"
    return (
        '<div style="font-size:0.8em;padding:0 0.5em">'
        f'<div style="height:8px;border-radius:3px;background:{gradient}"></div>'
        '<div style="display:flex;justify-content:space-between">'
        f"<span>0°</span><span>{math.degrees(limit):.0f}°</span></div>"
        "<div>arrows: where the camera would look from, turned from the nominal view "
        "by the learned viewpoint (colour: the turn)</div></div>"
    )
