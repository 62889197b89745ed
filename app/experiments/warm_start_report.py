"""``experiment operators --warm-start``: run the leave-one-out protocol, write and print it."""

from __future__ import annotations

import json
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from app.experiments.operator_study import StudyConfig
from app.experiments.progress import progress_bar
from app.experiments.results import results_folder, rounded, write_json
from app.experiments.warm_start_study import (
    CONDITIONS,
    WarmStartRun,
    run_warm_start,
    warm_start_curves,
    warm_start_rows,
)


def targets(runs: list[WarmStartRun]) -> list[dict[str, Any]]:
    """The issue's targets, each with the measured mean and whether it holds."""
    curves = warm_start_curves(runs)
    none_first = curves["no learning"][0]
    population = curves["population"]
    return [
        {
            "target": "population first session <= 50 % of no learning's",
            "measured": rounded(population[0], 2),
            "bound": rounded(0.5 * none_first, 2),
            "met": bool(population[0] <= 0.5 * none_first),
        },
        {
            "target": "population total over the sessions <= one session without learning",
            "measured": rounded(float(np.sum(population)), 2),
            "bound": rounded(none_first, 2),
            "met": bool(np.sum(population) <= none_first),
        },
        {
            "target": "population last session <= 0.2",
            "measured": rounded(population[-1], 2),
            "bound": 0.2,
            "met": bool(population[-1] <= 0.2),
        },
    ]


def run_warm_start_command(config: StudyConfig, seeds: list[int], results: Path, *, as_json: bool) -> int:
    """Run, write ``warm_start_…json`` and the learning-curve PNG, print the table."""
    from app.experiments.figures import plot_warm_start

    visits_per_seed = config.operators * config.sessions * config.visits * (1 + len(CONDITIONS))
    with progress_bar() as progress:
        task = progress.add_task("visits, leave-one-out", total=visits_per_seed * len(seeds))
        runs = run_warm_start(config, seeds, on_visit=lambda: progress.advance(task))
    rows = warm_start_rows(runs)
    curves = warm_start_curves(runs)
    checks = targets(runs)
    folder = results_folder(results)
    stem = f"warm_start_n{config.operators}_s{config.sessions}_seeds{'-'.join(map(str, seeds))}"
    limits = {"50 % of no learning's first session": 0.5 * curves["no learning"][0]}
    figure = plot_warm_start(curves, limits, folder / f"{stem}_learning_curves.png")
    data = write_json(
        folder / f"{stem}.json",
        {
            "config": {**asdict(config), "seeds": seeds},
            "warm_start": rows,
            "curves": {name: [rounded(v, 3) for v in values] for name, values in curves.items()},
            "targets": checks,
        },
    )
    files = [str(figure), str(data)]
    if as_json:
        print(json.dumps({"warm_start": rows, "targets": checks, "files": files}))
        return 0
    from rich.console import Console
    from rich.table import Table

    console = Console(width=None if sys.stdout.isatty() else 130, highlight=False)
    console.print(
        f"Leave-one-out over {config.operators} operators × {config.sessions} sessions × "
        f"{config.visits} visits, seeds {seeds}: the held-out operator's interventions, "
        "mean over the held-out operators."
    )
    table = Table()
    for column in ("condition", "seed", "session 1", f"session {config.sessions}", "total"):
        table.add_column(column, justify="left" if column == "condition" else "right")
    for row in rows:
        table.add_row(
            str(row["condition"]),
            str(row["seed"]),
            f"{row['interventions_first']:.2f}",
            f"{row['interventions_last']:.2f}",
            f"{row['interventions_total']:.2f}",
        )
    for condition in CONDITIONS:
        values = curves[condition]
        table.add_row(
            f"[b]{condition}[/b]", "mean", f"{values[0]:.2f}", f"{values[-1]:.2f}", f"{sum(values):.2f}"
        )
    console.print(table)
    for check in checks:
        mark = "met" if check["met"] else "NOT met"
        console.print(f"  {check['target']}: {check['measured']} against {check['bound']}: {mark}")
    for file in files:
        console.print(f"  wrote {file}")
    return 0
