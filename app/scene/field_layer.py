"""The learned zoom field and the M-RAN units in the viser scene, per browser.

Drawn from an independent copy of one network (``PreferenceMemory.network``), so the
control loop's memory is never touched while the scene computes. Each browser chooses
whose field it shows (``ClientControls``), so the nodes are that client's own
(``client.scene``). A field is computed once per (operator, tool, revision) and shared by
every browser that shows it, on a grid over the work volume and the network's units
(:class:`~app.scene.field_region.FieldRegion`), so a field taught outside the work volume
shows where it was taught; the box drawn is the work volume. A viewport that looks through
the camera hides its nodes, as the operator's video monitor shows no field.
"""

from __future__ import annotations

import html
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh
import viser

from app.learning.mran import MRAN
from app.scene.colour_scale import colour_limit, diverging_colours, legend_html
from app.scene.field_grid import DRAW_THRESHOLD_M, FieldGrid, FieldSample, UnitsSample, units_to_draw
from app.scene.field_region import FieldRegion
from app.scene.revision_pictures import RevisionPictures, redraw_due

POINT_SIZE_M = 0.018  # [m] between the grid's spacings over the work volume (1.3 cm in x, 5.8 in y)
UNIT_OPACITY = 0.35
_SPHERE = trimesh.creation.icosphere(subdivisions=2, radius=1.0)  # scaled by the widths

FieldKey = tuple[str, str]  # (operator, tool)
#: The panel's title: short lines that wrap anywhere (a long name breaks, not the panel).
TITLE_STYLE = "overflow-wrap:anywhere;line-height:1.4"


def field_title(key: FieldKey, revision: int, field: FieldSample, units: UnitsSample) -> str:
    """The panel's title (html): whose field, its revision, units and the drawn peak."""
    operator, tool = (html.escape(name) for name in key)
    drawn = units.weights.shape[0]
    count = f"{units.total} units" + (f" ({drawn} drawn)" if units.total > drawn else "")
    if field.points.shape[0]:
        peak = f"peak {100.0 * field.peak_offset:+.1f} cm"
    else:
        peak = f"none drawn (all under {100.0 * DRAW_THRESHOLD_M:.1f} cm)"
    return (
        f'<div style="{TITLE_STYLE}"><b>Learned zoom field</b> · rev {revision}<br>'
        f"<code>{operator}</code> · <code>{tool}</code><br>{count} · {peak}</div>"
    )


def box_edges(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The 12 edges of an axis-aligned box as line segments (12, 2, 3) [m]."""
    corners = np.array(
        [[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])]
    )
    pairs = [
        (i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1
    ]  # corners differing in one coordinate
    return np.array([[corners[i], corners[j]] for i, j in pairs])


@dataclass(frozen=True)
class FieldPicture:
    """One computed field: points, units, colour limit, and the words that go with it."""

    key: FieldKey
    revision: int
    grid: FieldGrid  # sampled: the work volume and the units
    field: FieldSample
    units: UnitsSample
    limit: float  # [m] half-range of the colour scale
    title: str  # html
    legend: str  # html

    @classmethod
    def compute(cls, region: FieldRegion, network: MRAN, key: FieldKey, revision: int) -> FieldPicture:
        """Evaluate ``network`` (the key's copy at ``revision``) on the region's grid around
        its units, and at the centres of the units drawn."""
        every = network.units()
        grid = region.grid(every.centres, every.widths)
        units = units_to_draw(network)
        field = grid.evaluate(network, also_at=units.centres)
        limit = colour_limit(np.array([field.peak]))  # units beyond it saturate
        return cls(
            key,
            revision,
            grid,
            field,
            units,
            limit,
            field_title(key, revision, field, units),
            legend_html(limit),
        )


class _ClientNodes:
    """One browser's field points, unit ellipsoids and work-volume box."""

    def __init__(self, client: viser.ClientHandle, region: FieldRegion) -> None:
        self.scene = client.scene
        self.box = self.scene.add_line_segments(
            "/field/work_volume",
            box_edges(region.work_low, region.work_high),
            (120, 120, 130),
            thickness=0.004,
        )
        self.points: viser.PointCloudHandle | None = None
        self.units: viser.BatchedMeshHandle | None = None
        self.shown = (True, True, True)  # points, units, box
        self.picture: FieldPicture | None = None
        self.drawn_at = -float("inf")  # [s] monotonic

    def draw(self, picture: FieldPicture) -> None:
        points_on, units_on, _ = self.shown
        field, units, limit = picture.field, picture.units, picture.limit
        if field.points.shape[0]:
            self.points = self.scene.add_point_cloud(
                "/field/points",
                field.points.astype(np.float32),
                diverging_colours(field.offsets, limit),
                point_size=POINT_SIZE_M,
                point_shape="circle",
                precision="float32",
                visible=points_on,
            )
        elif self.points is not None:
            self.points.remove()
            self.points = None
        count = units.weights.shape[0]
        if count:
            self.units = self.scene.add_batched_meshes_simple(
                "/field/units",
                _SPHERE.vertices,
                _SPHERE.faces,
                batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (count, 1)),
                batched_positions=units.centres,
                batched_scales=units.widths,
                batched_colors=diverging_colours(units.weights, limit),
                opacity=UNIT_OPACITY,
                cast_shadow=False,
                receive_shadow=False,
                lod="off",
                visible=units_on,
            )
        elif self.units is not None:
            self.units.remove()
            self.units = None
        self.picture = picture

    def show(self, points: bool, units: bool, box: bool) -> None:
        self.shown = (points, units, box)
        for handle, visible in ((self.points, points), (self.units, units), (self.box, box)):
            if handle is not None:
                handle.visible = visible  # sends only on a change


class FieldLayer:
    """Each browser's point grid of the learned offset, unit ellipsoids and work-volume box.

    Call from one thread only (the scene thread).
    """

    def __init__(self, region: FieldRegion, interval_s: float = 0.5) -> None:
        self.region = region
        self.interval_s = interval_s  # [s] least time between two redraws for one browser
        self.redraws = 0  # fields computed (for tests and the bench)
        self.shown_points = 0  # of the field computed last
        self.shown_units = 0
        self.total_units = 0
        self.key: FieldKey | None = None  # (operator, tool) computed last
        self.revision = -1  # memory revision computed last
        self._pictures: RevisionPictures[FieldPicture] = RevisionPictures()
        self._clients: dict[int, _ClientNodes] = {}

    # -- clients ---------------------------------------------------------------------------
    def add_client(self, client: viser.ClientHandle) -> None:
        """Give a new browser its own field nodes (drawn at its first :meth:`update`)."""
        self._clients[client.client_id] = _ClientNodes(client, self.region)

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

    def picture_of(self, client_id: int) -> FieldPicture | None:
        """The field a browser shows now, or None."""
        nodes = self._clients.get(client_id)
        return None if nodes is None else nodes.picture

    # -- drawing ---------------------------------------------------------------------------
    def update(
        self, client_id: int, key: FieldKey, revision: int, network: Callable[[], MRAN], now: float
    ) -> FieldPicture | None:
        """Draw ``key`` at ``revision`` for one browser, unless it shows that already or
        was redrawn less than ``interval_s`` ago; ``network()`` gives the key's copy and is
        called only when no other browser's picture of it can be reused. Returns the
        browser's picture (None before its first)."""
        nodes = self._clients.get(client_id)
        if nodes is None:
            return None
        if not redraw_due(nodes.picture, key, revision, nodes.drawn_at, now, self.interval_s):
            return nodes.picture
        picture, computed = self._pictures.get(
            key, revision, lambda: FieldPicture.compute(self.region, network(), key, revision)
        )
        if computed:
            self._record(picture)
        nodes.draw(picture)
        nodes.drawn_at = now
        return picture

    def _record(self, picture: FieldPicture) -> None:
        self.redraws += 1
        self.key, self.revision = picture.key, picture.revision
        self.shown_points = int(picture.field.points.shape[0])
        self.shown_units = int(picture.units.weights.shape[0])
        self.total_units = picture.units.total
