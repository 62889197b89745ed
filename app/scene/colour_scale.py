"""The diverging colour scale of the learned zoom field and of the M-RAN units.

An offset of the zoom distance [m] maps to blue when the operator wants the camera
closer (negative), to a neutral grey at zero and to red when they want it farther
(positive). The scale is symmetric about zero and its limit is rounded up to a
1-2-5 step in centimetres, so the legend reads in round numbers and changes rarely.
"""

from __future__ import annotations

import math

import numpy as np

#: Colour stops from the scale's lower limit to its upper limit (RGB, 0-255).
CLOSER_RGB = (37, 99, 235)  # blue: the operator pulled the camera closer
NEUTRAL_RGB = (205, 205, 205)  # grey, visible on viser's light background
FARTHER_RGB = (220, 38, 38)  # red: the operator pushed the camera away
MIN_LIMIT_M = 0.05  # [m] narrowest scale, so small corrections do not look saturated


def colour_limit(values: np.ndarray, minimum: float = MIN_LIMIT_M) -> float:
    """The scale's half-range [m]: max |value| rounded up to 1, 2 or 5 × 10^k cm."""
    peak = float(np.max(np.abs(values))) if np.size(values) else 0.0
    peak = max(peak, minimum)
    decade = 10.0 ** math.floor(math.log10(peak))
    for step in (1.0, 2.0, 5.0, 10.0):
        if peak <= step * decade * (1.0 + 1e-9):
            return step * decade
    return 10.0 * decade  # pragma: no cover - the loop always returns


def diverging_colours(values: np.ndarray, limit: float) -> np.ndarray:
    """RGB colours (N, 3) uint8 of ``values`` [m] on the scale [-limit, +limit]."""
    if not limit > 0.0:
        raise ValueError(f"limit must be > 0, got {limit!r}")
    t = np.clip(np.asarray(values, dtype=float) / limit, -1.0, 1.0)[:, None]
    neutral = np.asarray(NEUTRAL_RGB, dtype=float)
    towards = np.where(t < 0.0, np.asarray(CLOSER_RGB, float), np.asarray(FARTHER_RGB, float))
    return np.rint(neutral + np.abs(t) * (towards - neutral)).astype(np.uint8)


def _css(rgb: tuple[int, int, int]) -> str:
    return f"rgb({rgb[0]},{rgb[1]},{rgb[2]})"


def legend_html(limit: float) -> str:
    """The legend: a colour bar (a CSS gradient, no image) labelled ±``limit`` [m] and 0."""
    cm = f"{limit * 100.0:g}"
    gradient = f"linear-gradient(to right, {_css(CLOSER_RGB)}, {_css(NEUTRAL_RGB)}, {_css(FARTHER_RGB)})"
    return (
        '<div style="font-size:0.8em;padding:0 0.5em">'
        f'<div style="height:12px;border-radius:3px;background:{gradient}"></div>'
        '<div style="display:flex;flex-wrap:wrap;justify-content:space-between">'
        f"<span>−{cm} cm closer</span><span>0</span><span>+{cm} cm farther</span></div>"
        "<div>learned zoom offset (points and units)</div></div>"
    )
