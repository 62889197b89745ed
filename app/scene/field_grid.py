"""The learned zoom field sampled on a grid, and the units to draw.

The field is the network's output f(p), the learned offset of the zoom distance [m]
at tool position p (paper eq. (3)); the grid spans a box around the work volume and the
network's units (:mod:`app.scene.field_region`), and the units' centres are sampled too,
so that the peak the panel reports is the memory's, not a grid point's beside it. Only
points whose |offset| reaches a threshold are drawn, so an untaught memory shows an
empty work volume rather than a block of neutral points hiding the tool.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.learning.mran import MRAN

GRID_SHAPE = (20, 20, 10)  # points along x, y, z of the sampled box
DRAW_THRESHOLD_M = 0.002  # [m] grid points with a smaller |offset| are not drawn
MAX_UNITS_DRAWN = 300  # the units with the largest |weight| are drawn, at most this many


@dataclass(frozen=True)
class FieldSample:
    """The field at the grid points worth drawing."""

    points: np.ndarray  # (M, 3) [m] world
    offsets: np.ndarray  # (M,) [m] learned zoom offset at each point
    peak: float  # [m] largest |offset| over every sampled point
    peak_offset: float = 0.0  # [m] the signed offset there (< 0: closer)


@dataclass(frozen=True)
class UnitsSample:
    """The M-RAN units to draw as ellipsoids."""

    centres: np.ndarray  # (K, 3) [m]
    widths: np.ndarray  # (K, 3) [m], σ of exp(−Σ (x−μ)²/σ²): φ = 1/e at one width
    weights: np.ndarray  # (K,) [m], α_k
    total: int  # units in the network (≥ K when capped)


class FieldGrid:
    """A regular grid over a box; evaluates a network's field on it."""

    def __init__(
        self,
        low: tuple[float, float, float],
        high: tuple[float, float, float],
        shape: tuple[int, int, int] = GRID_SHAPE,
        threshold: float = DRAW_THRESHOLD_M,
    ) -> None:
        low_a, high_a = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
        if low_a.shape != (3,) or high_a.shape != (3,) or np.any(high_a <= low_a):
            raise ValueError(f"need low < high in every axis, got {low} and {high}")
        if len(shape) != 3 or min(shape) < 2:
            raise ValueError(f"shape needs three counts of at least 2, got {shape}")
        self.low, self.high, self.shape, self.threshold = low_a, high_a, tuple(shape), threshold
        axes = [np.linspace(low_a[i], high_a[i], shape[i]) for i in range(3)]
        mesh = np.meshgrid(*axes, indexing="ij")
        self.points = np.stack([m.ravel() for m in mesh], axis=1)  # (N, 3) [m]

    @property
    def spacing(self) -> np.ndarray:
        """Distance between neighbouring grid points along x, y, z [m]."""
        return (self.high - self.low) / (np.asarray(self.shape) - 1)

    def inside(self, points: np.ndarray) -> np.ndarray:
        """The rows of ``points`` (K, 3) [m] within the grid's box (bounds included)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        return points[np.all((points >= self.low) & (points <= self.high), axis=1)]

    def evaluate(self, network: MRAN, also_at: np.ndarray | None = None) -> FieldSample:
        """The network's offsets on the grid and at the points ``also_at`` (K, 3) [m] of
        the box (the units' centres); keeps the points at or above the threshold."""
        points = self.points if also_at is None else np.vstack([self.points, self.inside(also_at)])
        offsets = np.asarray(network.predict_many(points), dtype=float)
        shown = np.abs(offsets) >= self.threshold
        if not offsets.size:
            return FieldSample(points[shown], offsets[shown], 0.0, 0.0)
        at = int(np.argmax(np.abs(offsets)))
        return FieldSample(points[shown], offsets[shown], float(abs(offsets[at])), float(offsets[at]))


def units_to_draw(network: MRAN, cap: int = MAX_UNITS_DRAWN) -> UnitsSample:
    """The network's units, capped at ``cap`` by largest |weight|."""
    units = network.units()
    centres = np.asarray(units.centres, dtype=float).reshape(-1, 3)
    widths = np.asarray(units.widths, dtype=float).reshape(-1, 3)
    weights = np.asarray(units.weights, dtype=float).reshape(-1)
    total = weights.shape[0]
    if total > cap:
        keep = np.sort(np.argsort(-np.abs(weights), kind="stable")[:cap])
        centres, widths, weights = centres[keep], widths[keep], weights[keep]
    return UnitsSample(centres, widths, weights, total)
