"""The learned zoom field and the M-RAN units in the viser scene, with their legend.

Drawn from an independent copy of one network (``PreferenceMemory.network``), so the
control loop's memory is never touched while the scene computes. The caller decides
when to redraw (on a new memory revision). The field is computed once per redraw and
sent to each browser as that client's own nodes (``client.scene``): a viewport that
looks through the camera hides them, as the operator's video monitor shows no field,
while the overview beside it keeps them.
"""

from __future__ import annotations

import numpy as np
import trimesh
import viser

from app.learning.mran import MRAN
from app.scene.colour_scale import colour_limit, diverging_colours, legend_html
from app.scene.field_grid import FieldGrid, FieldSample, UnitsSample, units_to_draw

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


class _ClientNodes:
    """One browser's field points, unit ellipsoids and work-volume box."""

    def __init__(self, client: viser.ClientHandle, grid: FieldGrid) -> None:
        self.scene = client.scene
        self.box = self.scene.add_line_segments(
            "/field/work_volume", box_edges(grid.low, grid.high), (120, 120, 130), thickness=0.004
        )
        self.points: viser.PointCloudHandle | None = None
        self.units: viser.BatchedMeshHandle | None = None
        self.shown = (True, True, True)  # points, units, box

    def draw(self, field: FieldSample, units: UnitsSample, limit: float) -> None:
        points_on, units_on, _ = self.shown
        if field.points.shape[0]:
            self.points = self.scene.add_point_cloud(
                "/field/points", field.points.astype(np.float32),
                diverging_colours(field.offsets, limit), point_size=POINT_SIZE_M,
                point_shape="circle", precision="float32", visible=points_on,
            )
        elif self.points is not None:
            self.points.remove()
            self.points = None
        count = units.weights.shape[0]
        if count:
            self.units = self.scene.add_batched_meshes_simple(
                "/field/units", _SPHERE.vertices, _SPHERE.faces,
                batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (count, 1)),
                batched_positions=units.centres, batched_scales=units.widths,
                batched_colors=diverging_colours(units.weights, limit),
                opacity=UNIT_OPACITY, cast_shadow=False, receive_shadow=False, lod="off",
                visible=units_on,
            )
        elif self.units is not None:
            self.units.remove()
            self.units = None

    def show(self, points: bool, units: bool, box: bool) -> None:
        self.shown = (points, units, box)
        for handle, visible in ((self.points, points), (self.units, units), (self.box, box)):
            if handle is not None:
                handle.visible = visible  # sends only on a change


class FieldLayer:
    """Point grid of the learned offset, unit ellipsoids, work-volume box and legend.

    Call from one thread only (the scene thread): :meth:`draw`, :meth:`add_client`,
    :meth:`remove_client` and :meth:`show`.
    """

    def __init__(self, server: viser.ViserServer, grid: FieldGrid, gui_folder: str = "Learned field"):
        self.grid = grid
        self.redraws = 0  # how many times a network was drawn (for tests and the bench)
        self.limit = colour_limit(np.zeros(0))  # [m] current half-range of the colour scale
        self.shown_points = 0
        self.shown_units = 0
        self.total_units = 0
        self.key: tuple[str, str] | None = None  # (operator, tool) last drawn
        self.revision = -1  # memory revision last drawn
        self._field = FieldSample(np.zeros((0, 3)), np.zeros(0), 0.0)
        self._units = UnitsSample(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), 0)
        self._clients: dict[int, _ClientNodes] = {}
        with server.gui.add_folder(gui_folder):
            self._title = server.gui.add_markdown("**Learned zoom field** (no network yet)")
            self._legend = server.gui.add_html(legend_html(self.limit))

    # -- clients ---------------------------------------------------------------------------
    def add_client(self, client: viser.ClientHandle) -> None:
        """Give a new browser its own field nodes, drawn with the current field."""
        nodes = _ClientNodes(client, self.grid)
        nodes.draw(self._field, self._units, self.limit)
        self._clients[client.client_id] = nodes

    def remove_client(self, client_id: int) -> None:
        """Forget a browser that left (its nodes went with it)."""
        self._clients.pop(client_id, None)

    def show(self, client_id: int, *, points: bool, units: bool, box: bool = True) -> None:
        """Show or hide one browser's point grid, ellipsoids and box."""
        nodes = self._clients.get(client_id)
        if nodes is not None:
            nodes.show(points, units, box)

    def visible_in(self, client_id: int) -> tuple[bool, bool] | None:
        """(points, units) shown to a browser, or None if it has no field nodes."""
        nodes = self._clients.get(client_id)
        return None if nodes is None else nodes.shown[:2]

    # -- drawing ---------------------------------------------------------------------------
    def draw(self, network: MRAN, operator: str, tool: str, revision: int) -> None:
        """Redraw the field and the units of ``network`` (the key's copy at ``revision``)."""
        field = self.grid.evaluate(network)
        units = units_to_draw(network)
        self.limit = colour_limit(np.array([field.peak]))  # units beyond it saturate
        self._field, self._units = field, units
        for nodes in list(self._clients.values()):
            nodes.draw(field, units, self.limit)
        drawn = units.weights.shape[0]
        capped = f" ({drawn} largest drawn)" if units.total > drawn else ""
        self._title.content = (
            f"**Learned zoom field** of `{operator}` with `{tool}`  \n"
            f"revision {revision}, {units.total} units{capped}, peak {100.0 * field.peak:.1f} cm"
        )
        self._legend.content = legend_html(self.limit)
        self.shown_points = int(field.points.shape[0])
        self.shown_units = int(drawn)
        self.total_units = units.total
        self.key, self.revision = (operator, tool), revision
        self.redraws += 1
