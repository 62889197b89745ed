"""``learning-camera experiment operators``: simulated operators, learners compared.

N operators (:mod:`app.experiments.simulated_operator`), each with hidden preferences
per tool, do S sessions of visits to points of interest on the structure with 3 tools
(:mod:`app.experiments.visits`). Every learner (:mod:`app.experiments.learners`) sees
the same seeded operators, visits and noise; per session the study counts joystick
interventions (correction episodes), the time spent correcting and the zoom error on
arrival, averaged over the operators. With ``--viewpoint`` the operators also want a
viewpoint per place and correct each angle as they correct the zoom; interventions then
count zoom and viewpoint episodes together (the viewpoint's also apart). Each visit runs the real Algorithm 1
(:class:`~app.loop.learning_camera.LearningCamera`) tick by tick through the arrival and
correction phase over a lag model of the camera distance
(:mod:`app.experiments.zoom_plant`), not the whole two-robot controller: see
``docs/experiments.md`` for why and how close it is.

With ``--warm-start`` it runs the leave-one-out protocol of
:mod:`app.experiments.warm_start_study` instead (a new operator from an empty memory,
from the others' population prior, and without learning), over ``--seeds``.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from app.experiments.learners import learner_factories
from app.experiments.progress import progress_bar
from app.experiments.results import results_folder, rounded, write_json
from app.experiments.simulated_operator import SimulatedOperator, make_operators, with_viewpoints
from app.experiments.study import SessionFigures, run_visits, session_figures
from app.experiments.visits import Visit, points_of_interest, schedule
from app.kinematics import load_cell_description
from app.learning.presets import PRESETS
from app.loop.learning_camera import ViewpointParameters


@dataclass(frozen=True)
class StudyConfig:
    """The study's size and seed."""

    operators: int = 5
    sessions: int = 10
    visits: int = 12  # per operator and session
    points: int = 18  # points of interest on the structure
    seed: int = 0
    presets: tuple[str, ...] = ("paper", "product")
    viewpoint: bool = False  # the operators also want a viewpoint per place


def make_world(config: StudyConfig) -> tuple[list[SimulatedOperator], list[Visit]]:
    """The seeded operators and visit schedule every learner sees."""
    description = load_cell_description()
    low, high = np.array(description.work_volume_min), np.array(description.work_volume_max)
    tools = list(description.tools)
    rng = np.random.default_rng(config.seed)
    operators = make_operators(config.operators, tools, low, high, rng)
    pois = points_of_interest(config.points, tools, low, high, rng)
    visits = schedule(pois, config.operators, config.sessions, config.visits, rng)
    if config.viewpoint:  # from a seed of their own: the zoom world stays the same
        limits = ViewpointParameters()
        operators = with_viewpoints(
            operators,
            tools,
            low,
            high,
            np.random.default_rng([config.seed, 2]),
            (limits.max_azimuth, limits.max_elevation),
        )
    return operators, visits


def run_study(
    config: StudyConfig, on_visit: Callable[[], None] | None = None
) -> dict[str, list[SessionFigures]]:
    """Learning curves per learner, in the order of :func:`learner_factories`."""
    operators, visits = make_world(config)
    curves = {}
    for name, factory in learner_factories(config.presets).items():
        outcomes = run_visits(factory(), operators, visits, seed=config.seed, on_visit=on_visit)
        curves[name] = session_figures(outcomes, config.operators)
    return curves


def summary(curves: dict[str, list[SessionFigures]]) -> list[dict[str, Any]]:
    """The table: per learner, first and last session and totals."""
    rows = []
    for name, figures in curves.items():
        first, last = figures[0], figures[-1]
        rows.append(
            {
                "learner": name,
                "interventions_first": rounded(first.interventions, 2),
                "interventions_last": rounded(last.interventions, 2),
                "interventions_total": rounded(sum(f.interventions for f in figures), 2),
                "correcting_s_first": rounded(first.correcting_time, 2),
                "correcting_s_last": rounded(last.correcting_time, 2),
                "arrival_error_m_first": rounded(first.arrival_error),
                "arrival_error_m_last": rounded(last.arrival_error),
                "gave_up_total": sum(f.gave_up for f in figures),
                "view_interventions_first": rounded(first.view_interventions, 2),
                "view_interventions_last": rounded(last.view_interventions, 2),
                "view_arrival_error_deg_first": rounded(first.view_arrival_error_deg, 2),
                "view_arrival_error_deg_last": rounded(last.view_arrival_error_deg, 2),
            }
        )
    return rows


def session_rows(curves: dict[str, list[SessionFigures]]) -> list[dict[str, Any]]:
    """Every learner's every session, JSON-ready."""
    return [
        {"learner": name, **{k: (rounded(v, 4) if isinstance(v, float) else v) for k, v in asdict(f).items()}}
        for name, figures in curves.items()
        for f in figures
    ]


def write_files(config: StudyConfig, curves: dict[str, list[SessionFigures]], folder: Path) -> list[str]:
    """The learning curves (PNG) and all figures (JSON); returns the paths."""
    from app.experiments.figures import plot_learning_curves

    stem = f"operators_n{config.operators}_s{config.sessions}_seed{config.seed}"
    if config.viewpoint:
        stem += "_viewpoint"
    figure = plot_learning_curves(curves, folder / f"{stem}_learning_curves.png")
    data = write_json(
        folder / f"{stem}.json",
        {
            "config": asdict(config),
            "table": summary(curves),
            "sessions": session_rows(curves),
        },
    )
    return [str(figure), str(data)]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``experiment operators`` (``--json`` is added by the CLI)."""
    defaults = StudyConfig()
    parser.add_argument("--results", type=Path, default=Path("results"), help="folder for the files")
    parser.add_argument("--operators", type=int, default=defaults.operators, help="simulated operators")
    parser.add_argument("--sessions", type=int, default=defaults.sessions, help="sessions per operator")
    parser.add_argument("--visits", type=int, default=defaults.visits, help="visits per session")
    parser.add_argument("--points", type=int, default=defaults.points, help="points of interest")
    parser.add_argument("--seed", type=int, default=defaults.seed, help="seed of operators and visits")
    parser.add_argument(
        "--presets",
        default=",".join(defaults.presets),
        help=f"M-RAN presets to compare, comma separated ({', '.join(sorted(PRESETS))})",
    )
    parser.add_argument(
        "--viewpoint",
        action="store_true",
        help="the operators also want a viewpoint per place (zoom and viewpoint "
        "interventions counted together)",
    )
    parser.add_argument(
        "--warm-start",
        action="store_true",
        help="leave-one-out: each operator in turn is new and starts from an empty memory, "
        "the others' population prior, or no learning",
    )
    parser.add_argument(
        "--seeds", default="0,1,2", help="seeds of the --warm-start protocol, comma separated"
    )


def _config(args: argparse.Namespace) -> StudyConfig:
    presets = tuple(name for name in args.presets.split(",") if name)
    unknown = sorted(set(presets) - set(PRESETS))
    if unknown:
        raise SystemExit(f"unknown preset(s) {unknown}; available: {sorted(PRESETS)}")
    for name in ("operators", "sessions", "visits", "points"):
        if getattr(args, name) < 1:
            raise SystemExit(f"--{name} must be >= 1")
    return StudyConfig(
        args.operators, args.sessions, args.visits, args.points, args.seed, presets, args.viewpoint
    )


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise SystemExit(f"--seeds takes integers separated by commas, got {text!r}") from None
    if not seeds or any(seed < 0 for seed in seeds):
        raise SystemExit("--seeds needs at least one seed, each >= 0")
    return seeds


def run(args: argparse.Namespace) -> int:
    """Run the study; print the table (or with ``--json`` the table as JSON)."""
    config = _config(args)
    if args.warm_start:
        from app.experiments.warm_start_report import run_warm_start_command

        return run_warm_start_command(config, _seeds(args.seeds), args.results, as_json=args.json)
    total = config.operators * config.sessions * config.visits * len(learner_factories(config.presets))
    with progress_bar() as progress:
        task = progress.add_task("visits, all learners", total=total)
        curves = run_study(config, on_visit=lambda: progress.advance(task))
    files = write_files(config, curves, results_folder(args.results))
    if args.json:
        print(json.dumps({"table": summary(curves), "files": files}))
        return 0
    from app.experiments.study_report import print_study

    print_study(config, curves, summary(curves), files, width=None if sys.stdout.isatty() else 130)
    return 0
