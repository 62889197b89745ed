"""``learning-camera experiment visibility``: is the tool point in sight, with and without
occlusion avoidance?

The real two-robot controller (:class:`~app.control.CellController`) in simulated time at
100 Hz on three courses (:mod:`app.experiments.visibility_courses`): the paper's course,
full yaw turns of the tool at A, B and C, and the GR's arm crossing the line of sight.
Each course runs twice in the same invocation, occlusion avoidance off and on, on fresh
robots. "Visible" is as defined in :mod:`app.kinematics.line_of_sight` (in the 60° 4:3
view, and a 1 cm line of sight touching no GR or structure body). Files: the time series
of every run (both robots' joints per tick in model order, with the joint names), and one
figure per course.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from app.control import CameraControlParameters
from app.experiments.progress import progress_bar
from app.experiments.results import results_folder, write_json
from app.experiments.visibility_courses import COURSES
from app.experiments.visibility_run import TOOL, VisibilityRun, run_course
from app.kinematics import CellModel, load_cell_description


def run_visibility_experiment(
    cell: CellModel, courses: tuple[str, ...] = COURSES, rate: float = 100.0, on_run=None
) -> list[VisibilityRun]:
    """Each course with avoidance off, then on; ``on_run(run)`` after each."""
    runs = []
    for course in courses:
        for avoidance in (False, True):
            runs.append(run_course(cell, course, avoidance, rate))
            if on_run is not None:
                on_run(runs[-1])
    return runs


def write_files(cell: CellModel, runs: list[VisibilityRun], folder: Path) -> list[str]:
    """The time series (JSON) and a figure per course (PNG); returns the paths."""
    from app.experiments.visibility_figures import plot_visibility

    margin = CameraControlParameters().sight_margin
    series = write_json(
        folder / "visibility_time_series.json",
        {
            "fr_joints": list(cell.fr.joint_names),
            "gr_joints": list(cell.gr.joint_names),
            "tool": TOOL,
            "sight_margin_m": margin,
            "runs": [run.to_json() for run in runs],
        },
    )
    paths = [series]
    for course in dict.fromkeys(run.course for run in runs):
        mine = [run for run in runs if run.course == course]
        paths.append(plot_visibility(mine, margin, folder / f"visibility_{course}.png"))
    return [str(path) for path in paths]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``experiment visibility`` (``--json`` is added by the CLI)."""
    parser.add_argument("--results", type=Path, default=Path("results"), help="folder for the files")
    parser.add_argument(
        "--courses", nargs="+", choices=COURSES, default=list(COURSES), help="courses to run (default: all)"
    )
    parser.add_argument("--rate", type=float, default=100.0, help="control rate [Hz]")


def run(args: argparse.Namespace) -> int:
    """Run the experiment; print a table (or with ``--json`` the figures as JSON)."""
    cell = CellModel(load_cell_description())
    with progress_bar() as progress:
        task = progress.add_task("courses × avoidance off/on", total=2 * len(args.courses))
        runs = run_visibility_experiment(
            cell, tuple(args.courses), args.rate, lambda _: progress.advance(task)
        )
    files = write_files(cell, runs, results_folder(args.results))
    rows: list[dict[str, Any]] = [run.summary() for run in runs]
    if args.json:
        print(json.dumps({"courses": rows, "files": files}))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title="Tool point in sight (visible: in the 60° view, line of sight clear)")
    columns = (
        "course",
        "avoidance",
        "ticks",
        "visible",
        "occluded",
        "least LOS clearance",
        "pointing p99",
        "least clearance",
        "stalled moves",
    )
    for column in columns:
        table.add_column(column, justify="left" if column == "course" else "right")
    for row in rows:
        table.add_row(
            row["course"],
            "on" if row["avoidance"] else "off",
            str(row["ticks"]),
            f"{100.0 * row['visible_ratio']:.2f} %",
            str(row["occluded_ticks"]),
            f"{100.0 * row['min_los_clearance_m']:.1f} cm",
            f"{row['pointing_error_p99_deg']:.2f}°",
            f"{100.0 * row['min_clearance_m']:.1f} cm",
            str(row["stalled_moves"]),
        )
    console = Console()
    console.print(table)
    for path in files:
        console.print(f"  {path}")
    return 0
