"""The learned zoom field and the M-RAN units in the viser scene, with their legend.

Drawn from an independent copy of one network (``PreferenceMemory.network``), so the
control loop's memory is never touched while the scene computes. The caller decides
when to redraw (on a new memory revision); drawing costs one ``predict_many`` over the
grid plus two scene messages.
"""

from __future__ import annotations

import numpy as np
import trimesh
import viser

from app.learning.mran import MRAN
from app.scene.colour_scale import colour_limit, diverging_colours, legend_html
from app.scene.field_grid import FieldGrid, units_to_draw

FIELD_NODE = "/field/points"
UNITS_NODE = "/field/units"
BOX_NODE = "/field/work_volume"
POINT_SIZE_M = 0.018  # [m] a little under the grid spacing, so neighbours stay apart
UNIT_OPACITY = 0.35
_SPHERE = trimesh.creation.icosphere(subdivisions=2, radius=1.0)  # scaled by the widths


def box_edges(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The 12 edges of an axis-aligned box as line segments (12, 2, 3) [m]."""
    corners = np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                        for z in (low[2], high[2])])
    pairs = [(i, j) for i in range(8) for j in range(i + 1, 8)
             if bin(i ^ j).count("1") == 1]  # corners differing in one coordinate
    return np.array([[corners[i], corners[j]] for i, j in pairs])


class FieldLayer:
    """Point grid of the learned offset, unit ellipsoids, work-volume box and legend."""

    def __init__(self, server: viser.ViserServer, grid: FieldGrid, gui_folder: str = "Learned field"):
        self.server = server
        self.grid = grid
        self.redraws = 0  # how many times a network was drawn (for tests and the bench)
        self.limit = colour_limit(np.zeros(0))  # [m] current half-range of the colour scale
        self.shown_points = 0
        self.shown_units = 0
        self.total_units = 0
        self.key: tuple[str, str] | None = None  # (operator, tool) last drawn
        self.revision = -1  # memory revision last drawn
        self._points: viser.PointCloudHandle | None = None
        self._units: viser.BatchedMeshHandle | None = None
        self._show_points = True
        self._show_units = True
        server.scene.add_line_segments(
            BOX_NODE, box_edges(grid.low, grid.high), (120, 120, 130), thickness=0.004
        )
        with server.gui.add_folder(gui_folder):
            self._title = server.gui.add_markdown("**Learned zoom field** (no network yet)")
            self._legend = server.gui.add_html(legend_html(self.limit))

    # -- visibility, set from the GUI ------------------------------------------------------
    def set_visible(self, *, points: bool | None = None, units: bool | None = None) -> None:
        """Show or hide the point grid and the unit ellipsoids."""
        if points is not None:
            self._show_points = points
            if self._points is not None:
                self._points.visible = points
        if units is not None:
            self._show_units = units
            if self._units is not None:
                self._units.visible = units

    # -- drawing ---------------------------------------------------------------------------
    def draw(self, network: MRAN, operator: str, tool: str, revision: int) -> None:
        """Redraw the field and the units of ``network`` (the key's copy at ``revision``)."""
        field = self.grid.evaluate(network)
        units = units_to_draw(network)
        self.limit = colour_limit(np.concatenate([[field.peak], np.abs(units.weights)]))
        with self.server.atomic():
            self._draw_points(field.points, field.offsets)
            self._draw_units(units.centres, units.widths, units.weights)
            self._title.content = (
                f"**Learned zoom field** of `{operator}` with `{tool}`  \n"
                f"revision {revision}, {units.total} units"
                + (f" ({units.weights.shape[0]} largest drawn)" if units.total > units.weights.shape[0]
                   else "")
                + f", peak {100.0 * field.peak:.1f} cm"
            )
            self._legend.content = legend_html(self.limit)
        self.shown_points = int(field.points.shape[0])
        self.shown_units = int(units.weights.shape[0])
        self.total_units = units.total
        self.key, self.revision = (operator, tool), revision
        self.redraws += 1

    def _draw_points(self, points: np.ndarray, offsets: np.ndarray) -> None:
        if points.shape[0] == 0:
            if self._points is not None:
                self._points.visible = False
            return
        self._points = self.server.scene.add_point_cloud(
            FIELD_NODE, points.astype(np.float32), diverging_colours(offsets, self.limit),
            point_size=POINT_SIZE_M, point_shape="circle", precision="float32",
            visible=self._show_points,
        )

    def _draw_units(self, centres: np.ndarray, widths: np.ndarray, weights: np.ndarray) -> None:
        if weights.shape[0] == 0:
            if self._units is not None:
                self._units.visible = False
            return
        count = weights.shape[0]
        self._units = self.server.scene.add_batched_meshes_simple(
            UNITS_NODE, _SPHERE.vertices, _SPHERE.faces,
            batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (count, 1)),
            batched_positions=centres,
            batched_scales=widths,
            batched_colors=diverging_colours(weights, self.limit),
            opacity=UNIT_OPACITY, cast_shadow=False, receive_shadow=False, lod="off",
            visible=self._show_units,
        )
