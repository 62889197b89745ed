"""Where the learned fields are sampled: the work volume and wherever the memory has units.

An operator jogs the GR's tool wherever the task takes it and teaches there, also outside
the cell's ``[work_volume]``; a grid over the work volume alone would then show nothing of
what was learned. The sampled box is the smallest that holds the work volume and every
unit's centre outside it with :data:`MARGIN_WIDTHS` of its widths around it (at two
widths a unit's response is e⁻⁴ ≈ 2 % of its weight along an axis), clamped to the *cell
bound*: the work volume grown by :data:`CELL_REACH_M` on every side, above the floor. A
unit beyond the bound (an imported memory, a centre the learning moved off) still shows as
an ellipsoid, but cannot stretch the grid over the whole hall. The grid keeps its number of points
(:data:`~app.scene.field_grid.GRID_SHAPE`), so a redraw samples as many points however
wide the box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.kinematics.cell_description import CellDescription
from app.scene.field_grid import GRID_SHAPE, FieldGrid

MARGIN_WIDTHS = 2.0  # the box holds each unit's centre ± this many of its widths σ
CELL_REACH_M = 1.0  # [m] the cell bound: the work volume grown by this on every side
FLOOR_Z_M = 0.0  # [m] the cell bound's lowest z: the floor


@dataclass(frozen=True)
class FieldRegion:
    """The work volume, the cell bound around it, and the grid shape to sample with."""

    work_low: np.ndarray  # (3,) [m] world, the work volume's lower corner
    work_high: np.ndarray  # (3,) [m]
    bound_low: np.ndarray  # (3,) [m] no grid reaches below this
    bound_high: np.ndarray  # (3,) [m] nor above this
    shape: tuple[int, int, int] = GRID_SHAPE

    @classmethod
    def around(
        cls,
        work_low: tuple[float, float, float],
        work_high: tuple[float, float, float],
        reach_m: float = CELL_REACH_M,
        shape: tuple[int, int, int] = GRID_SHAPE,
    ) -> FieldRegion:
        """The region of a work volume, bounded ``reach_m`` [m] around it and above the floor."""
        low, high = np.asarray(work_low, dtype=float), np.asarray(work_high, dtype=float)
        if low.shape != (3,) or high.shape != (3,) or np.any(high <= low):
            raise ValueError(f"need low < high in every axis, got {work_low} and {work_high}")
        bound_low = low - reach_m
        bound_low[2] = min(low[2], max(FLOOR_Z_M, bound_low[2]))
        return cls(low, high, bound_low, high + reach_m, (int(shape[0]), int(shape[1]), int(shape[2])))

    @classmethod
    def of_cell(cls, description: CellDescription) -> FieldRegion:
        """The region of the cell description's work volume."""
        return cls.around(description.work_volume_min, description.work_volume_max)

    def box(self, centres: np.ndarray, widths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The lower and upper corner [m] of the box to sample for units at ``centres``
        (K, 3) [m] with ``widths`` (K, 3) [m]: the work volume and, for each unit whose
        centre lies outside it, that centre ± :data:`MARGIN_WIDTHS` widths, within the cell
        bound. Units inside the work volume leave the box (and the grid's spacing) as the
        work volume's."""
        centres = np.asarray(centres, dtype=float).reshape(-1, 3)
        widths = np.abs(np.asarray(widths, dtype=float).reshape(-1, 3))
        finite = np.all(np.isfinite(centres) & np.isfinite(widths), axis=1)
        inside = np.all((centres >= self.work_low) & (centres <= self.work_high), axis=1)
        outside = finite & ~inside
        low, high = self.work_low.copy(), self.work_high.copy()
        if np.any(outside):
            reach = MARGIN_WIDTHS * widths[outside]
            low = np.minimum(low, (centres[outside] - reach).min(axis=0))
            high = np.maximum(high, (centres[outside] + reach).max(axis=0))
        return (np.clip(low, self.bound_low, self.bound_high), np.clip(high, self.bound_low, self.bound_high))

    def grid(self, centres: np.ndarray, widths: np.ndarray) -> FieldGrid:
        """The grid over :meth:`box` of these units, with :attr:`shape` points."""
        low, high = self.box(centres, widths)
        return FieldGrid(tuple(low), tuple(high), self.shape)
