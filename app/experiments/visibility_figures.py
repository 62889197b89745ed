"""The visibility experiment's figure: line-of-sight clearance over time, occlusions shaded."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # after matplotlib.use: the backend must be chosen first
import numpy as np

from app.experiments.visibility_run import VisibilityRun


def _shade(axes: plt.Axes, time: np.ndarray, hidden: np.ndarray) -> None:
    """Shade the spans where the tool point was not visible, in light red."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], hidden.astype(int), [0]])))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        axes.axvspan(time[start], time[stop - 1], color="#f4b6b6", lw=0)


def plot_visibility(runs: list[VisibilityRun], margin: float, path: Path) -> Path:
    """One panel per run of a course (avoidance off, on): clearance against time."""
    figure, panels = plt.subplots(
        len(runs), 1, figsize=(9.0, 2.4 * len(runs) + 0.6), dpi=120, sharex=True, squeeze=False
    )
    for panel, run in zip(panels[:, 0], runs, strict=True):
        time = np.arange(len(run)) * run.dt
        hidden = ~np.asarray(run.visible)
        _shade(panel, time, hidden)
        panel.plot(
            time, 100.0 * np.asarray(run.los_clearance), color="C0", lw=1.0, label="line-of-sight clearance"
        )
        panel.axhline(100.0 * margin, color="C2", ls="--", lw=0.8, label="margin")
        panel.axhline(0.0, color="0.3", lw=0.8)
        state = "on" if run.avoidance else "off"
        panel.set_title(
            f"{run.course}, occlusion avoidance {state}: "
            f"visible {100.0 * (1.0 - hidden.mean()):.2f} % of {len(run)} ticks "
            "(red: hidden)",
            fontsize="medium",
        )
        panel.set_ylabel("clearance [cm]")
        panel.grid(alpha=0.3)
    panels[0, 0].legend(loc="upper right", fontsize="small")
    panels[-1, 0].set_xlabel("time [s] (clearance capped at the distance it is measured to)")
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path
