"""The learned viewpoint field in the viser scene, per browser: one batch of arrows.

For the (operator, tool) a browser shows (``ClientControls``, as for the zoom field), an
arrow starts at each point of the field grid (over the work volume and the viewpoint
networks' units, :class:`~app.scene.field_region.FieldRegion`; on every
:func:`x_stride`-th grid plane along x, where the grid is denser than along y and z, so
that arrows about as long as the spacing do not run into one another) and at each unit's
centre, where the viewpoint networks turn the view by 1° or more, and points,
:data:`ARROW_LENGTH_M` long, toward where the camera would sit seen from there
(:mod:`app.scene.viewpoint_field` defines the direction and its reference, the
nominal camera position at the tick the picture was computed); its colour reads the turn.
All arrows are one ``add_arrows`` node of the browser's own scene (``client.scene``).

A picture is computed once per (operator, tool, revision) and shared by the browsers that
show it; a browser is redrawn only when the revision it shows changes (and at most every
``interval_s``), not when the camera moves. A browser can switch the arrows off, and a
viewport that looks through the camera hides them, as the operator's monitor shows none.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import viser

from app.learning.mran import MRAN
from app.learning.preference_networks import PreferenceNetworks
from app.scene.field_grid import MAX_UNITS_DRAWN, FieldGrid, units_to_draw
from app.scene.field_region import FieldRegion
from app.scene.revision_pictures import RevisionPictures, redraw_due
from app.scene.viewpoint_field import (
    ViewpointSample,
    magnitude_colours,
    offset_limit,
    sample_viewpoint,
    viewpoint_legend_html,
)

ARROW_LENGTH_M = 0.07  # [m] about the grid spacing along y and z
SHAFT_RADIUS_M = 0.0025  # [m]
HEAD_RADIUS_M = 0.007  # [m]
HEAD_LENGTH_M = 0.02  # [m]
NODE = "/viewpoint_field/arrows"

ViewKey = tuple[str, str]  # (operator, tool)


def x_stride(grid: FieldGrid) -> int:
    """Every how many grid planes along x an arrow plane lies: about the grid's spacing
    along y and z apart (every fourth plane, 5.3 cm, over the cell's work volume alone)."""
    spacing = grid.spacing
    return max(1, round(float(min(spacing[1], spacing[2]) / spacing[0])))


def arrow_points(grid: FieldGrid, stride: int | None = None) -> np.ndarray:
    """The grid points that may carry an arrow (M, 3) [m]: every ``stride``-th plane
    along x (default :func:`x_stride`), all along y and z."""
    stride = x_stride(grid) if stride is None else stride
    return grid.points.reshape(*grid.shape, 3)[::stride].reshape(-1, 3)


def viewpoint_units(networks: PreferenceNetworks) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every unit's centres and widths (K, 3) [m] of the viewpoint networks, and the
    distinct centres (L, 3) [m] of the units with the largest |weight| (at most
    :data:`~app.scene.field_grid.MAX_UNITS_DRAWN` in all), where arrows start too."""
    nets: list[MRAN] = [n for n in (networks.azimuth, networks.elevation) if n is not None and n.n_units]
    every = [n.units() for n in nets]
    centres = np.vstack([np.reshape(u.centres, (-1, 3)) for u in every] or [np.zeros((0, 3))])
    widths = np.vstack([np.reshape(u.widths, (-1, 3)) for u in every] or [np.zeros((0, 3))])
    cap = MAX_UNITS_DRAWN // max(1, len(nets))
    largest = [units_to_draw(n, cap).centres for n in nets] or [np.zeros((0, 3))]
    return centres, widths, np.unique(np.vstack(largest), axis=0)


@dataclass(frozen=True)
class ViewpointPicture:
    """One computed viewpoint field: its arrows, colours, and the legend line."""

    key: ViewKey
    revision: int
    grid: FieldGrid  # sampled: the work volume and the units
    points: np.ndarray  # (N, 3) [m] where arrows may start: grid planes and unit centres
    sample: ViewpointSample
    arrows: np.ndarray  # (M, 2, 3) [m] from each point along its learned direction
    colours: np.ndarray  # (M, 3) uint8
    legend: str  # html

    @classmethod
    def compute(
        cls,
        region: FieldRegion,
        networks: PreferenceNetworks,
        key: ViewKey,
        revision: int,
        reference_camera: np.ndarray,
    ) -> ViewpointPicture:
        """Evaluate the key's viewpoint networks (a copy at ``revision``) on the region's
        grid around their units, and at the centres of their largest units."""
        centres, widths, starts = viewpoint_units(networks)
        grid = region.grid(centres, widths)
        points = np.vstack([arrow_points(grid), grid.inside(starts)])
        sample = sample_viewpoint(points, networks, reference_camera)
        count = sample.points.shape[0]
        limit = offset_limit(sample.peak)
        arrows = np.stack([sample.points, sample.points + ARROW_LENGTH_M * sample.directions], axis=1)
        legend = viewpoint_legend_html(limit if count else None)
        if count:
            legend += (
                f'<div style="font-size:0.8em;padding:0 0.5em">{count} points, '
                f"largest turn {math.degrees(sample.peak):.1f}°</div>"
            )
        return cls(
            key, revision, grid, points, sample, arrows, magnitude_colours(sample.offsets, limit), legend
        )


class _ClientArrows:
    """One browser's arrows node (None while there is nothing to draw)."""

    def __init__(self, client: viser.ClientHandle) -> None:
        self.scene = client.scene
        self.arrows: viser.ArrowsHandle | None = None
        self.shown = True
        self.picture: ViewpointPicture | None = None
        self.drawn_at = -float("inf")  # [s] monotonic

    def draw(self, picture: ViewpointPicture) -> None:
        if picture.arrows.shape[0]:
            self.arrows = self.scene.add_arrows(
                NODE,
                picture.arrows.astype(np.float32),
                picture.colours,
                shaft_radius=SHAFT_RADIUS_M,
                head_radius=HEAD_RADIUS_M,
                head_length=HEAD_LENGTH_M,
                visible=self.shown,
            )
        elif self.arrows is not None:
            self.arrows.remove()
            self.arrows = None
        self.picture = picture

    def show(self, shown: bool) -> None:
        self.shown = shown
        if self.arrows is not None:
            self.arrows.visible = shown  # sends only on a change


class ViewpointLayer:
    """Each browser's arrows of the learned viewpoint. Call from one thread only."""

    def __init__(self, region: FieldRegion, interval_s: float = 0.5) -> None:
        self.region = region
        self.interval_s = interval_s  # [s] least time between two redraws for one browser
        self.redraws = 0  # pictures computed (for tests)
        self._pictures: RevisionPictures[ViewpointPicture] = RevisionPictures()
        self._clients: dict[int, _ClientArrows] = {}

    def add_client(self, client: viser.ClientHandle) -> None:
        """Give a new browser its own arrows (drawn at its first :meth:`update`)."""
        self._clients[client.client_id] = _ClientArrows(client)

    def remove_client(self, client_id: int) -> None:
        """Forget a browser that left (its nodes went with it)."""
        self._clients.pop(client_id, None)

    def show(self, client_id: int, shown: bool) -> None:
        """Show or hide one browser's arrows."""
        nodes = self._clients.get(client_id)
        if nodes is not None:
            nodes.show(shown)

    def drawn_in(self, client_id: int) -> tuple[viser.ArrowsHandle | None, ViewpointPicture | None]:
        """A browser's arrows node (None: none drawn) and the picture it shows."""
        nodes = self._clients.get(client_id)
        return (None, None) if nodes is None else (nodes.arrows, nodes.picture)

    def update(
        self,
        client_id: int,
        key: ViewKey,
        revision: int,
        networks: Callable[[], PreferenceNetworks],
        reference_camera: Callable[[], np.ndarray],
        now: float,
    ) -> ViewpointPicture | None:
        """Draw ``key`` at ``revision`` for one browser, unless it shows that already or
        was redrawn less than ``interval_s`` ago. ``networks()`` gives the key's copy and
        ``reference_camera()`` the nominal camera position [m, world]; both are called only
        when no other browser's picture of it can be reused. Returns the browser's picture."""
        nodes = self._clients.get(client_id)
        if nodes is None:
            return None
        if not redraw_due(nodes.picture, key, revision, nodes.drawn_at, now, self.interval_s):
            return nodes.picture
        picture, computed = self._pictures.get(
            key,
            revision,
            lambda: ViewpointPicture.compute(self.region, networks(), key, revision, reference_camera()),
        )
        if computed:
            self.redraws += 1
        nodes.draw(picture)
        nodes.drawn_at = now
        return picture
