"""The experiments' figures as PNG files (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # after matplotlib.use: the backend must be chosen first
import numpy as np

from app.experiments.study import SessionFigures
from app.experiments.time_series import TimeSeries


def _shade_still(axes: plt.Axes, time: np.ndarray, phases: Sequence[str]) -> None:
    """Shade where the GR stands still (pauses), as light grey bands."""
    still = np.array([phase != "move" for phase in phases])
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        axes.axvspan(time[start], time[stop - 1], color="0.92", lw=0)


def plot_transition(
    learning: TimeSeries, zero_state: TimeSeries, transition: int, label: str, path: Path
) -> Path:
    """Fig. 6: zoom distance against time during one transition of the learning run."""
    ticks = learning.indices(transition)
    time = learning.time[ticks] - learning.time[ticks[0]]
    figure, axes = plt.subplots(figsize=(7.0, 3.6), dpi=120)
    _shade_still(axes, time, [learning.phase[i] for i in ticks])
    axes.plot(time, np.asarray(learning.zoom_distance)[ticks], color="C0", label="measured distance")
    axes.plot(time, np.asarray(learning.commanded)[ticks], color="C1", ls="--", label="zoomDist (memory)")
    base = zero_state.indices(transition)
    if base.size:
        zero_time = zero_state.time[base] - zero_state.time[base[0]]
        axes.plot(
            zero_time, np.asarray(zero_state.zoom_distance)[base], color="0.5", ls=":", label="0-state run"
        )
    axes.set_xlabel("time in the transition [s] (grey: GR paused)")
    axes.set_ylabel("zoom distance [m]")
    axes.set_title(f"Transition {transition} ({label}), learning run")
    axes.legend(loc="best", fontsize="small")
    axes.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path


def plot_course(learning: TimeSeries, labels: Mapping[int, str], path: Path) -> Path:
    """The whole learning run: zoom distance, memory output and joystick against time."""
    time = learning.time
    figure, (top, bottom) = plt.subplots(
        2, 1, figsize=(9.0, 4.8), dpi=120, sharex=True, gridspec_kw={"height_ratios": [3, 1]}
    )
    top.plot(time, learning.zoom_distance, color="C0", label="measured distance")
    top.plot(time, learning.commanded, color="C1", ls="--", label="zoomDist (memory)")
    transitions = np.asarray(learning.transition)
    for number in labels:
        ticks = np.flatnonzero(transitions == number)
        if ticks.size:
            top.axvline(time[ticks[0]], color="0.7", lw=0.8)
            top.text(time[ticks[0]], top.get_ylim()[1], f" {number}", va="top", fontsize="small")
    top.set_ylabel("zoom distance [m]")
    top.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, fontsize="small", frameon=False)
    top.grid(alpha=0.3)
    bottom.plot(time, learning.joystick_zoom, color="C2")
    bottom.set_ylabel("joystick j")
    bottom.set_xlabel("time [s]")
    bottom.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path


def plot_learning_curves(curves: Mapping[str, Sequence[SessionFigures]], path: Path) -> Path:
    """Per-session interventions, time correcting and arrival error, one line per learner."""
    figure, panels = plt.subplots(1, 3, figsize=(13.0, 4.8), dpi=110)
    columns = (
        ("interventions", "interventions per operator", 1.0),
        ("correcting_time", "time correcting per operator [s]", 1.0),
        ("arrival_error", "zoom error on arrival [cm]", 100.0),
    )
    for panel, (field, title, scale) in zip(panels, columns, strict=True):
        for i, (name, figures) in enumerate(curves.items()):
            sessions = [f.session for f in figures]
            values = [getattr(f, field) * scale for f in figures]
            style = "--" if name.startswith(("no learning", "shared", "k-NN")) else "-"
            panel.plot(sessions, values, style, marker="o", ms=3, color=f"C{i}", label=name)
        panel.set_title(title, fontsize="medium")
        panel.set_xlabel("session")
        panel.grid(alpha=0.3)
        panel.set_ylim(bottom=0)
    handles, labels = panels[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="lower center", ncol=4, fontsize="small", frameon=False)
    figure.tight_layout(rect=(0.0, 0.14, 1.0, 1.0))
    figure.savefig(path)
    plt.close(figure)
    return path


def plot_warm_start(
    curves: Mapping[str, Sequence[float]], first_targets: Mapping[str, float], path: Path
) -> Path:
    """A new operator's interventions per session in each warm-start condition (mean over
    held-out operators and seeds), with the targets drawn as dotted lines."""
    figure, panel = plt.subplots(figsize=(7.0, 4.4), dpi=110)
    for i, (name, values) in enumerate(curves.items()):
        sessions = np.arange(1, len(values) + 1)
        style = "--" if name == "no learning" else "-"
        panel.plot(sessions, values, style, marker="o", ms=3, color=f"C{i}", label=name)
    for label, value in first_targets.items():
        panel.axhline(value, color="0.5", lw=0.8, ls=":")
        panel.annotate(label, (10, value), fontsize="x-small", color="0.35", ha="right", va="bottom")
    panel.set_xlabel("session of the new operator")
    panel.set_ylabel("interventions per session")
    panel.set_title("A new operator: empty memory, population prior, no learning", fontsize="medium")
    panel.grid(alpha=0.3)
    panel.set_ylim(bottom=0)
    panel.legend(fontsize="small", frameon=False)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path
