"""``learning-camera bench mran`` on tiny problems: the output has the documented shape."""

from __future__ import annotations

import argparse
import json

from app.bench import mran_bench
from app.learning.benchmark_problems import (
    hermite,
    hermite_problem,
    mackey_glass_problem,
    mackey_glass_series,
)


def small_run(monkeypatch, json_output: bool) -> None:
    monkeypatch.setattr(mran_bench, "hermite_problem", lambda: hermite_problem(n_train=150))
    monkeypatch.setattr(
        mran_bench, "mackey_glass_problem", lambda: mackey_glass_problem(n_train=150, n_test=20)
    )
    monkeypatch.setattr(mran_bench, "SPEED_UNITS", (10, 20))
    parser = argparse.ArgumentParser()
    parser.add_argument("--json", action="store_true")
    mran_bench.add_arguments(parser)
    args = parser.parse_args(["--calls", "20", "--global-max-units", "10"])
    args.json = json_output
    assert mran_bench.run(args) == 0


def test_json_output_is_exactly_the_documented_figures(monkeypatch, capsys):
    small_run(monkeypatch, json_output=True)
    captured = capsys.readouterr()
    figures = json.loads(captured.out)
    assert set(figures) == {"rows", "accuracy"}
    row_keys = {"learner", "units", "learn_us_p50", "predict_us_p50", "state_bytes"}
    assert all(set(row) == row_keys for row in figures["rows"])
    learners = {(row["learner"], row["units"]) for row in figures["rows"]}
    assert ("mran-local", 20) in learners and ("mran-global", 10) in learners
    assert ("mran-global", 20) not in learners and "mran-global at K=20" in captured.err
    accuracy_keys = {"learner", "problem", "units", "rmse", "ndei"}
    assert all(set(row) == accuracy_keys for row in figures["accuracy"])
    assert {row["problem"] for row in figures["accuracy"]} == {"hermite", "mackey-glass"}
    assert len(figures["accuracy"]) == 8


def test_human_output_has_tables_and_p99(monkeypatch, capsys):
    small_run(monkeypatch, json_output=False)
    out = capsys.readouterr().out
    assert "Accuracy" in out and "Speed" in out and "p99" in out and "skipped" in out


def test_benchmark_problems_have_the_standard_shapes():
    problem = hermite_problem()
    assert problem.X_train.shape == (2000, 1) and problem.X_test.shape == (201, 1)
    assert problem.X_train.min() >= -4 and problem.X_train.max() <= 4
    assert hermite(0.0) == 1.1
    mg = mackey_glass_problem(n_train=100, n_test=10)
    assert mg.X_train.shape == (100, 4) and mg.y_test.shape == (10,)
    series = mackey_glass_series(300)
    assert series[0] == 1.2 and series[200:].min() > 0.2 and series[200:].max() < 1.5
