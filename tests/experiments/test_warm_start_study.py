"""The operator study's leave-one-out protocol: a new operator from an empty memory, the
others' population prior, or no learning."""

from __future__ import annotations

import json

import pytest

from app.cli import main
from app.experiments.operator_study import StudyConfig
from app.experiments.warm_start_study import CONDITIONS, run_warm_start, warm_start_curves, warm_start_rows

SMALL = StudyConfig(operators=4, sessions=4, visits=8, points=9)


pytestmark = pytest.mark.slow  # the leave-one-out study


@pytest.fixture(scope="module")
def runs():
    return run_warm_start(SMALL, [0])


def test_every_held_out_operator_runs_every_condition(runs):
    assert sorted((r.operator, r.condition) for r in runs) == sorted(
        (operator, condition) for operator in range(4) for condition in CONDITIONS
    )
    assert all(len(r.interventions) == 4 for r in runs)


def test_the_empty_condition_is_the_study_of_one_new_operator(runs):
    """An empty memory is today's new operator: the same visits as the standard study's,
    so its curve is the standard product M-RAN's for that operator."""
    from app.experiments.learners import TableMemory
    from app.experiments.operator_study import make_world
    from app.experiments.study import run_visits, session_figures
    from app.learning.presets import preset_parameters

    operators, visits = make_world(SMALL)
    own = [v for v in visits if v.operator == 2]
    memory = TableMemory(3, {**preset_parameters("product"), "ekf": "local"})
    figures = session_figures(run_visits(memory, operators, own, seed=0), 1)
    (empty,) = [r for r in runs if r.operator == 2 and r.condition == "empty"]
    assert empty.interventions == tuple(f.interventions for f in figures)


def test_the_population_prior_saves_first_session_corrections(runs):
    curves = warm_start_curves(runs)
    assert curves["population"][0] < curves["empty"][0] < curves["no learning"][0]
    assert sum(curves["population"]) < sum(curves["empty"])


def test_the_rows_are_means_per_condition_and_seed(runs):
    rows = warm_start_rows(runs)
    assert [(r["condition"], r["seed"]) for r in rows] == [(c, 0) for c in CONDITIONS]
    population = next(r for r in rows if r["condition"] == "population")
    assert population["interventions_first"] == round(warm_start_curves(runs)["population"][0], 2)


def test_the_command_prints_the_json_keys_and_writes_the_figure(tmp_path, capsys):
    argv = ["experiment", "operators", "--warm-start", "--seeds", "0", "--operators", "3"]
    argv += ["--sessions", "2", "--visits", "3", "--results", str(tmp_path), "--json"]
    assert main(argv) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    keys = {"condition", "seed", "interventions_first", "interventions_last", "interventions_total"}
    assert [set(row) for row in printed["warm_start"]] == [keys] * 3
    assert all(
        path.endswith((".png", ".json")) and (tmp_path / path.split("/")[-1]).exists()
        for path in printed["files"]
    )


def test_the_command_refuses_bad_seeds(tmp_path):
    with pytest.raises(SystemExit, match="seeds"):
        main(["experiment", "operators", "--warm-start", "--seeds", "zero", "--results", str(tmp_path)])
