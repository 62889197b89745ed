"""The human output of ``experiment operators``: the table and the learning curves."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from app.experiments.study import SessionFigures


def print_study(
    config: Any,
    curves: Mapping[str, Sequence[SessionFigures]],
    rows: Sequence[dict[str, Any]],
    files: Sequence[str],
    *,
    width: int | None = None,
) -> None:
    """Print the summary table, interventions per session, and the checks."""
    console = Console(width=width, highlight=False)
    s = config.sessions
    console.print(
        escape(
            f"{config.operators} operators × {config.sessions} sessions × {config.visits} visits to "
            f"{config.points} points of interest (3 tools), seed {config.seed}. Per operator and "
            "session: interventions (correction episodes), time correcting [s]; zoom error on "
            "arrival [cm], mean over visits."
        )
    )
    table = Table()
    for column in (
        "learner",
        "interv. s1",
        f"s{s}",
        "total",
        "correcting s1 [s]",
        f"s{s} [s]",
        "arrival err. s1 [cm]",
        f"s{s} [cm]",
        "gave up",
    ):
        left = column == "learner"
        table.add_column(escape(column), justify="left" if left else "right", no_wrap=left)
    for row in rows:
        table.add_row(
            escape(row["learner"]),
            f"{row['interventions_first']:.1f}",
            f"{row['interventions_last']:.1f}",
            f"{row['interventions_total']:.1f}",
            f"{row['correcting_s_first']:.1f}",
            f"{row['correcting_s_last']:.1f}",
            f"{100 * row['arrival_error_m_first']:.1f}",
            f"{100 * row['arrival_error_m_last']:.1f}",
            str(row["gave_up_total"]),
        )
    console.print(table)
    console.print("\nInterventions per operator, by session")
    curve = Table()
    curve.add_column("learner")
    for session in range(1, s + 1):
        curve.add_column(str(session), justify="right")
    for name, figures in curves.items():
        curve.add_row(escape(name), *(f"{f.interventions:.1f}" for f in figures))
    console.print(curve)
    last = {name: figures[-1].interventions for name, figures in curves.items()}
    for name, figures in curves.items():
        if not name.startswith("M-RAN"):
            continue
        preset = name[name.index("[") :]
        baselines = {"no learning": last["no learning"]}
        if f"shared M-RAN {preset}" in last:
            baselines["shared"] = last[f"shared M-RAN {preset}"]
        falls = figures[-1].interventions < figures[0].interventions
        below = all(last[name] < value for value in baselines.values())
        console.print(
            escape(
                f"{name}: interventions {figures[0].interventions:.1f} → {figures[-1].interventions:.1f} "
                f"({'falling' if falls else 'NOT falling'}); last session "
                f"{'below' if below else 'NOT below'} "
                + ", ".join(f"{key} ({value:.1f})" for key, value in baselines.items())
            )
        )
    for path in files:
        console.print(escape(f"wrote {path}"))
