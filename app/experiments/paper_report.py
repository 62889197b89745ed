"""The human output of ``experiment paper``: Tables 2 and 3 beside the paper's, and checks."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from app.experiments.emulated_operator import PAPER_PREFERENCES
from app.experiments.paper_runs import OPERATOR, PAPER_TABLE2, PAPER_TABLE3, TOOL, PaperRuns
from app.learning.presets import preset_parameters


def _zoom_table(rows: Sequence[dict[str, Any]], paper: Sequence[float]) -> Table:
    table = Table()
    table.add_column("Transition", justify="right")
    table.add_column("Location")
    table.add_column(escape("Zoom [m]"), justify="right")
    table.add_column("paper", justify="right", style="dim")
    for row, theirs in zip(rows, paper, strict=True):
        table.add_row(str(row["transition"]), row["location"], f"{row['zoom']:.3f}", f"{theirs:g}")
    return table


def print_report(
    runs: PaperRuns,
    table2: Sequence[dict[str, Any]],
    table3: Sequence[dict[str, Any]],
    retrieved: Sequence[dict[str, Any]],
    identical: bool,
    files: Sequence[str],
    *,
    width: int | None = None,
) -> None:
    """Print both tables, the retrieval figures and the files written."""
    console = Console(width=width, highlight=False)
    params = preset_parameters(runs.preset) or "Table 1"
    prefs = ", ".join(f"{place} {offset:+.1f}" for place, offset in PAPER_PREFERENCES.items())
    console.print(
        escape(
            f"Course A → B → C → B̃ → Ã → C̃ → Ã; X̃ is {runs.near * 1000:g} mm short of X. "
            f"M-RAN preset {runs.preset!r} ({params}). Zoom: learned offset [m] from the 1.0 m "
            "nominal distance at the end of each transition."
        )
    )
    console.print("\nTable 2. 0-state experiment (no operator input)")
    console.print(_zoom_table(table2, PAPER_TABLE2))
    ticks = len(runs.zero_state)
    zero = all(offset == 0.0 for offset in runs.zero_state.learned_offset)
    console.print(
        f"0-state: learned offset exactly 0 at all {ticks} ticks: {'yes' if zero else 'NO'}; FR "
        f"joint trajectory bit-identical to the plain camera control: {'yes' if identical else 'NO'}"
    )
    console.print(f"\nTable 3. Learning experiment (the operator prefers {prefs} m)")
    console.print(_zoom_table(table3, PAPER_TABLE3))
    console.print("\nRetrieved from memory (paper: −0.999 → −0.973, 0.531 → 0.529)")
    checks = Table()
    for column in (
        "place",
        "taught [m]",
        "back near it [m]",
        "off by",
        "at the taught point, end [m]",
        "off by ",
    ):
        checks.add_column(escape(column), justify="left" if column == "place" else "right")
    for row in retrieved:
        checks.add_row(
            row["place"],
            f"{row['taught']:.4f} (t{row['taught_in']})",
            f"{row['retrieved']:.4f} (t{row['back_in']})",
            f"{100 * row['retrieved_error']:.1f} %",
            f"{row['kept']:.4f}",
            f"{100 * row['kept_error']:.1f} %",
        )
    console.print(checks)
    units = runs.memory.network(OPERATOR, TOOL).units()
    widths = ", ".join(f"{w:.3f}" for w in units.widths[:, 0])
    console.print(escape(f"memory: {len(units.weights)} units, widths [m]: {widths}"))
    for path in files:
        console.print(escape(f"wrote {path}"))
