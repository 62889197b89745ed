"""``learning-camera experiment paper``: the paper's section 5, Tables 2 and 3 and Fig. 6.

The course of section 5.2 (:mod:`app.experiments.course`) on the simulated cell, the
real controller loop (Algorithm 1 over both robots) stepped at 100 Hz in simulated time:

1. the 0-state experiment (section 5.3): no operator input. Table 2. The FR joint
   trajectory is compared tick by tick with the plain active camera control (the
   controller alone at the nominal zoom, no memory): the paper says they "should be
   exactly identical";
2. the learning experiment (section 5.4): the emulated operator
   (:mod:`app.experiments.emulated_operator`) corrects the zoom at B, C and near A.
   Table 3; Fig. 6 is transition 6.

"Zoom" in the tables is the learned offset [m] from the 1.0 m nominal distance at the
end of the transition, as in the paper. Files: the full time series of both runs
(JSON), Fig. 6 and the whole learning run (PNG).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from app.control import CellController
from app.drivers.simulated_servo import simulated_drivers
from app.experiments.course import Leg, paper_course
from app.experiments.emulated_operator import PAPER_PREFERENCES, EmulatedOperator
from app.experiments.paper_report import print_report
from app.experiments.paper_runs import (
    FIGURE_TRANSITION,
    OPERATOR,
    RETRIEVALS,
    TOOL,
    PaperRuns,
)
from app.experiments.progress import progress_bar
from app.experiments.results import results_folder, rounded, write_json
from app.experiments.steppers import LearningStepper, PlainStepper
from app.experiments.time_series import TimeSeries
from app.kinematics import CellModel, load_cell_description
from app.learning import PreferenceMemory
from app.learning.presets import PRESETS, preset_parameters
from app.loop.learning_camera import LearningCamera, ZoomParameters


def run_paper_experiment(
    cell: CellModel,
    *,
    preset: str = "paper",
    near: float = 0.005,
    segments: int = 3,
    pause: float = 1.0,
    rate: float = 100.0,
    baselines: bool = True,
    on_leg: Callable[[Leg], None] | None = None,
) -> PaperRuns:
    """Run the course three times (0-state, plain controller, learning) on fresh robots.

    ``baselines`` False runs only the learning experiment (the other two stay empty).
    """
    dt = 1.0 / rate
    zoom = ZoomParameters(train_every=max(1, round(rate / 10.0)))
    params = preset_parameters(preset)
    locations = {name: np.array(loc.position) for name, loc in cell.description.locations.items()}
    legs = paper_course(locations, near)

    def fresh_controller() -> CellController:
        cell.select_tool(TOOL)
        fr, gr = simulated_drivers(cell, dt)
        return CellController(cell, fr, gr, dt)

    def operator(corrects: bool) -> EmulatedOperator:
        return EmulatedOperator(corrects=corrects, nominal=zoom.nominal, segments=segments, pause=pause)

    zero_state, plain = TimeSeries(dt), TimeSeries(dt)
    if baselines:
        zero_camera = LearningCamera(fresh_controller(), PreferenceMemory(3, params), zoom)
        zero_state = operator(False).run(LearningStepper(zero_camera, OPERATOR, TOOL), legs, on_leg)
        plain = operator(False).run(PlainStepper(fresh_controller(), zoom.nominal), legs, on_leg)
    memory = PreferenceMemory(3, params)
    camera = LearningCamera(fresh_controller(), memory, zoom)
    learning = operator(True).run(LearningStepper(camera, OPERATOR, TOOL), legs, on_leg)
    return PaperRuns(legs, zero_state, plain, learning, memory, preset, near)


def end_offset(series: TimeSeries, transition: int) -> float:
    """The learned offset [m] at the last tick of a transition."""
    return series.learned_offset[series.indices(transition)[-1]]


def table(series: TimeSeries, legs: list[Leg]) -> list[dict[str, Any]]:
    """Rows of Table 2 or 3: transition, location, zoom offset at its end [m]."""
    return [
        {
            "transition": leg.transition,
            "location": leg.label,
            "zoom": rounded(end_offset(series, leg.transition)),
        }
        for leg in legs
    ]


def retrievals(runs: PaperRuns) -> list[dict[str, Any]]:
    """Per place: taught, retrieved on coming back, and kept at the taught point at the end."""
    series, rows = runs.learning, []
    for place, taught_in, back_in in RETRIEVALS:
        taught = end_offset(series, taught_in)
        retrieved = end_offset(series, back_in)
        where = series.tool_position[series.indices(taught_in)[-1]]
        kept = runs.memory.calc(OPERATOR, TOOL, where)
        rows.append(
            {
                "place": place,
                "taught_in": taught_in,
                "taught": taught,
                "back_in": back_in,
                "retrieved": retrieved,
                "retrieved_error": abs(retrieved - taught) / abs(taught),
                "kept": kept,
                "kept_error": abs(kept - taught) / abs(taught),
            }
        )
    return rows


def fr_identical(a: TimeSeries, b: TimeSeries) -> bool:
    """Whether two runs' FR joint trajectories are bit-identical, tick by tick."""
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a.fr_q, b.fr_q, strict=True))


def write_files(runs: PaperRuns, folder: Path) -> list[str]:
    """The time series (JSON), Fig. 6 and the whole learning run (PNG); returns the paths."""
    from app.experiments.figures import plot_course, plot_transition

    stem = f"paper_{runs.preset}_near{runs.near * 1000:g}mm"
    labels = {leg.transition: leg.label for leg in runs.legs}
    series = write_json(
        folder / f"{stem}_time_series.json",
        {
            "preset": runs.preset,
            "mran_params": preset_parameters(runs.preset),
            "near_m": runs.near,
            "preferences_m": PAPER_PREFERENCES,
            "nominal_zoom_m": 1.0,
            "transitions": labels,
            "fr_identical_to_plain_control": fr_identical(runs.zero_state, runs.plain),
            "retrievals": retrievals(runs),
            "runs": {"zero_state": runs.zero_state.to_json(), "learning": runs.learning.to_json()},
        },
    )
    fig6 = plot_transition(
        runs.learning,
        runs.zero_state,
        FIGURE_TRANSITION,
        labels[FIGURE_TRANSITION],
        folder / f"{stem}_fig6.png",
    )
    course = plot_course(runs.learning, labels, folder / f"{stem}_course.png")
    return [str(path) for path in (series, fig6, course)]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``experiment paper`` (``--json`` is added by the CLI)."""
    parser.add_argument("--results", type=Path, default=Path("results"), help="folder for the files")
    parser.add_argument("--preset", choices=sorted(PRESETS), default="paper", help="M-RAN preset")
    parser.add_argument(
        "--near",
        type=float,
        default=0.005,
        help="how far short of B, A, C the operator stops on coming back [m]",
    )
    parser.add_argument("--segments", type=int, default=3, help="GR moves per transition")
    parser.add_argument("--pause", type=float, default=1.0, help="pause after each move [s]")
    parser.add_argument("--rate", type=float, default=100.0, help="control rate [Hz]")


def run(args: argparse.Namespace) -> int:
    """Run the experiment; print the tables (or with ``--json`` the tables as JSON)."""
    cell = CellModel(load_cell_description())
    with progress_bar() as progress:
        task = progress.add_task("0-state, plain control, learning", total=21)
        runs = run_paper_experiment(
            cell,
            preset=args.preset,
            near=args.near,
            segments=args.segments,
            pause=args.pause,
            rate=args.rate,
            on_leg=lambda leg: progress.advance(task),
        )
    files = write_files(runs, results_folder(args.results))
    table2, table3 = table(runs.zero_state, runs.legs), table(runs.learning, runs.legs)
    if args.json:
        print(json.dumps({"table2": table2, "table3": table3, "files": files}))
        return 0
    print_report(
        runs,
        table2,
        table3,
        retrievals(runs),
        fr_identical(runs.zero_state, runs.plain),
        files,
        width=None if sys.stdout.isatty() else 110,
    )
    return 0
