"""A simulated operator's hidden preference: a smooth zoom offset over the work volume.

    offset(p) = base + g·(p − p₀) + Σ_i h_i exp(−‖p − c_i‖² / w_i²),  clipped to [low, high]

a tilt over the work volume plus a few broad bumps (a close look here, a step back
there), different for every operator and tool. Lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PreferenceField:
    """A preferred zoom offset [m] as a smooth function of the tool position [m]."""

    base: float  # [m] offset at the centre p₀
    origin: np.ndarray  # p₀ [m], the work volume's centre
    gradient: np.ndarray  # g [m/m]
    bump_centres: np.ndarray  # (k, 3) [m]
    bump_widths: np.ndarray  # (k,) [m]
    bump_heights: np.ndarray  # (k,) [m]
    low: float = -0.5  # [m] closest preference: 0.5 m at the 1.0 m nominal
    high: float = 0.6  # [m] farthest preference: 1.6 m

    def __call__(self, p: np.ndarray) -> float:
        """The preferred offset at tool position ``p`` [m]."""
        p = np.asarray(p, dtype=float)
        d2 = np.sum((self.bump_centres - p) ** 2, axis=1)
        bumps = float(self.bump_heights @ np.exp(-d2 / self.bump_widths**2))
        value = self.base + float(self.gradient @ (p - self.origin)) + bumps
        return min(max(value, self.low), self.high)

    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        volume_min: np.ndarray,
        volume_max: np.ndarray,
        base: float,
        *,
        bumps: int = 2,
        tilt: float = 0.3,  # [m/m] largest gradient
        bump_height: float = 0.25,  # [m] largest bump
        bump_width: tuple[float, float] = (0.15, 0.35),  # [m]
    ) -> PreferenceField:
        """A random field around ``base`` [m] over the box [volume_min, volume_max] [m]."""
        low, high = np.asarray(volume_min, dtype=float), np.asarray(volume_max, dtype=float)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        return cls(
            base=base,
            origin=(low + high) / 2,
            gradient=direction * rng.uniform(0.0, tilt),
            bump_centres=rng.uniform(low, high, size=(bumps, 3)),
            bump_widths=rng.uniform(*bump_width, size=bumps),
            bump_heights=rng.uniform(-bump_height, bump_height, size=bumps),
        )
