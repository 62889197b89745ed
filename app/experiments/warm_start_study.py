"""The operator study's leave-one-out protocol: a new operator from the population prior.

For each seed and each operator in turn (the *held-out* one), the other operators' ten
sessions teach their memories (the product M-RAN, as the service runs it); from those
memories :func:`~app.learning.population_prior.build_population_prior` builds one prior
per tool, from the places where each of them corrected (the service's correction log).
The held-out operator then runs their own ten sessions, the same visits and noise, in
three conditions:

- ``empty``: today's new operator, an empty memory per tool;
- ``population``: every tool's memory starts as a copy of the others' prior;
- ``no learning``: a fixed nominal zoom (the plain active camera control).

Interventions are counted per session for the held-out operator alone; the table is the
mean over operators and seeds.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from app.experiments.learners import Memory, NoLearning, TableMemory
from app.experiments.operator_study import StudyConfig, make_world
from app.experiments.study import run_visits, session_figures
from app.learning.population_prior import OperatorField, build_population_prior
from app.learning.presets import preset_parameters

CONDITIONS = ("empty", "population", "no learning")
#: The memory the service runs: its default preset and EKF mode.
PRODUCT_PRESET = "product"


@dataclass(frozen=True)
class WarmStartRun:
    """One held-out operator's ten sessions in one condition."""

    condition: str
    seed: int
    operator: int
    interventions: tuple[float, ...]  # per session, in order

    @property
    def first(self) -> float:
        """Interventions in the first session."""
        return self.interventions[0]

    @property
    def last(self) -> float:
        """Interventions in the last session."""
        return self.interventions[-1]

    @property
    def total(self) -> float:
        """Interventions over all sessions."""
        return float(sum(self.interventions))


def run_warm_start(
    config: StudyConfig, seeds: Sequence[int], on_visit: Callable[[], None] | None = None
) -> list[WarmStartRun]:
    """Every seed's every held-out operator in every condition (see the module docstring)."""
    params = {**preset_parameters(PRODUCT_PRESET), "ekf": "local"}
    runs = []
    for seed in seeds:
        seeded = replace(config, seed=seed)
        operators, visits = make_world(seeded)
        everyone = TableMemory(3, params)  # each operator's keys are their own: one run teaches all
        outcomes = run_visits(everyone, operators, visits, seed=seed, on_visit=on_visit)
        taught: dict[tuple[int, str], list[np.ndarray]] = {}
        for visit, outcome in zip(visits, outcomes, strict=True):
            if outcome.corrected or outcome.view_corrections:
                taught.setdefault((visit.operator, visit.tool), []).append(visit.position)
        tools = sorted({visit.tool for visit in visits})
        for held in range(len(operators)):
            priors = {}
            for tool in tools:
                fields = [
                    OperatorField(
                        everyone.networks(operators[other].name, tool),
                        np.asarray(taught.get((other, tool), []), dtype=float).reshape(-1, 3),
                    )
                    for other in range(len(operators))
                    if other != held
                ]
                priors[tool] = build_population_prior(fields, params).networks.to_state()
            own = [visit for visit in visits if visit.operator == held]
            for condition in CONDITIONS:
                memory: Memory
                if condition == "no learning":
                    memory = NoLearning()
                else:
                    memory = TableMemory(3, params)
                    if condition == "population":
                        for tool, state in priors.items():
                            memory.load(operators[held].name, tool, state)
                figures = session_figures(run_visits(memory, operators, own, seed=seed, on_visit=on_visit), 1)
                runs.append(WarmStartRun(condition, seed, held, tuple(f.interventions for f in figures)))
    return runs


def warm_start_rows(runs: Sequence[WarmStartRun]) -> list[dict[str, float | int | str]]:
    """Per condition and seed, the mean over held-out operators (the ``--json`` rows)."""
    rows: list[dict[str, float | int | str]] = []
    for condition in CONDITIONS:
        for seed in sorted({run.seed for run in runs}):
            chosen = [run for run in runs if run.condition == condition and run.seed == seed]
            rows.append(
                {
                    "condition": condition,
                    "seed": seed,
                    "interventions_first": round(float(np.mean([r.first for r in chosen])), 2),
                    "interventions_last": round(float(np.mean([r.last for r in chosen])), 2),
                    "interventions_total": round(float(np.mean([r.total for r in chosen])), 2),
                }
            )
    return rows


def warm_start_curves(runs: Sequence[WarmStartRun]) -> dict[str, list[float]]:
    """Per condition, the mean interventions of each session over operators and seeds."""
    return {
        condition: [
            float(value)
            for value in np.mean([run.interventions for run in runs if run.condition == condition], axis=0)
        ]
        for condition in CONDITIONS
    }
