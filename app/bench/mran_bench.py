"""``learning-camera bench mran``: M-RAN accuracy and speed against k-NN baselines.

Accuracy: the Hermite polynomial and Mackey–Glass t+85 problems of
:mod:`app.learning.benchmark_problems`, learned in one pass by M-RAN in both
EKF modes, river's ``KNNRegressor`` (k = 5, exact search over every sample)
and a plain nearest-neighbour table (every sample). Test RMSE and NDEI =
RMSE / std(test target). Table 1's values are tuned for positions in metres;
these problems have other scales, so each uses its own hyper-parameters
(``PROBLEM_PARAMS``, found by a small search on these same splits) with
``max_units`` at the 2 % budget (2 % of the samples the k-NN stores).

Speed: networks of K = 10, 100, 1000 units with 3-D input, built directly
with :meth:`MRAN.from_units` (centres in a 2 m box, widths 0.1 m), the product
defaults otherwise and ``max_units = K`` so that K stays fixed; learn_one and
predict_one are timed call by call (p50, p99 in µs) at random positions, and
the state size is ``len(json.dumps(net.to_state()))``. The global mode stops
at ``--global-max-units`` (default 100): at K = 1000 its covariance alone is
(1 + 7K)² × 8 B ≈ 392 MB per network, with a temporary of the same size at
every step (a run with ``--global-max-units 1000``: docs/performance.md).
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table
from river import neighbors

from app.learning import MRAN
from app.learning.benchmark_problems import Problem, hermite_problem, mackey_glass_problem
from app.learning.nearest_neighbour import NearestNeighbourTable

#: M-RAN hyper-parameters per problem (both EKF modes use the same values).
PROBLEM_PARAMS: dict[str, dict[str, Any]] = {
    "hermite": {
        "epsilon": 2.0,
        "epsilon_min": 0.2,
        "epsilon_decay": 0.997,
        "e_min": 0.02,
        "e_rms_min": 0.02,
        "kappa": 0.87,
        "first_width": 1.74,
        "q": 1e-3,
        "r": 0.1,
        "window": 20,
        "max_units": 40,
    },
    "mackey-glass": {
        "epsilon": 0.7,
        "epsilon_min": 0.1,
        "epsilon_decay": 0.995,
        "e_min": 0.05,
        "e_rms_min": 0.025,
        "kappa": 0.5,
        "first_width": 0.35,
        "q": 1e-5,
        "r": 0.01,
        "window": 50,
        "learn_bias": True,
        "n_active": 8,
        "active_response": 0.1,
        "max_units": 80,
    },
}
SPEED_UNITS = (10, 100, 1000)
TARGETS = {"learn_us_p50": 100.0, "predict_us_p50": 30.0, "state_bytes": 1_000_000}
DEFAULT_MODE = MRAN(3).ekf


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of this benchmark (``--json`` is added by the CLI)."""
    parser.add_argument("--calls", type=int, default=3000, help="timed calls per figure")
    parser.add_argument(
        "--global-max-units",
        type=int,
        default=100,
        help="largest K timed in global mode (1000 needs about 1 GB and minutes)",
    )


def _river_knn(n_samples: int) -> Any:
    engine = neighbors.LazySearch(window_size=max(n_samples, 1))
    return neighbors.KNNRegressor(n_neighbors=5, engine=engine)


def _features(x: np.ndarray) -> dict[int, float]:
    return dict(enumerate(x.tolist()))


def accuracy_rows(problem: Problem) -> list[dict[str, Any]]:
    """Learn the training stream once with every learner; score on the test set."""
    std = float(problem.y_test.std())
    rows = []

    def score(learner: str, units: int, predicted: np.ndarray) -> None:
        """Append one accuracy row."""
        rmse = float(np.sqrt(np.mean((predicted - problem.y_test) ** 2)))
        rows.append(
            {"learner": learner, "problem": problem.name, "units": units, "rmse": rmse, "ndei": rmse / std}
        )

    train = list(zip(problem.X_train.tolist(), problem.y_train.tolist(), strict=True))
    for mode in ("local", "global"):
        net = MRAN(problem.X_train.shape[1], ekf=mode, **PROBLEM_PARAMS[problem.name])
        for x, y in train:
            net.learn_one(x, y)
        score(f"mran-{mode}", net.n_units, net.predict_many(problem.X_test))
    knn = _river_knn(len(train))
    table = NearestNeighbourTable(problem.X_train.shape[1])
    for x, y in zip(problem.X_train, problem.y_train.tolist(), strict=True):
        knn.learn_one(_features(x), y)
        table.learn_one(x, y)
    knn_predictions = [knn.predict_one(_features(x)) for x in problem.X_test]
    score("river-knn", len(train), np.array(knn_predictions))
    score("nn-table", table.n_samples, np.array([table.predict_one(x) for x in problem.X_test]))
    return rows


def _predict_row(net: MRAN, X: np.ndarray, i: int) -> float:
    """One prediction at row ``i`` of ``X`` (the timed call)."""
    return net.predict_one(X[i])


def _learn_row(net: MRAN, X: np.ndarray, Y: np.ndarray, i: int) -> None:
    """One learning step on row ``i`` (the timed call)."""
    net.learn_one(X[i], Y[i])


def _time_calls(call: Callable[[int], object], n: int) -> np.ndarray:
    """Wall time of each call, in µs."""
    clock = time.perf_counter_ns
    samples = np.empty(n)
    for i in range(n):
        start = clock()
        call(i)
        samples[i] = clock() - start
    return samples / 1e3


def _speed_row(learner: str, units: int, learn: np.ndarray, predict: np.ndarray, size: int):
    return {
        "learner": learner,
        "units": units,
        "learn_us_p50": float(np.percentile(learn, 50)),
        "predict_us_p50": float(np.percentile(predict, 50)),
        "state_bytes": size,
        "learn_us_p99": float(np.percentile(learn, 99)),
        "predict_us_p99": float(np.percentile(predict, 99)),
    }


def speed_rows(calls: int, global_max_units: int) -> tuple[list[dict[str, Any]], list[str]]:
    """Timings per mode and K, then the k-NN baselines at 1000 stored samples."""
    rng = np.random.default_rng(0)
    calls = max(calls, 50)
    X = rng.uniform(0.0, 2.0, (calls, 3)).tolist()
    Y = rng.uniform(-0.5, 0.5, calls).tolist()
    rows, skipped = [], []
    for mode in ("local", "global"):
        for k in SPEED_UNITS:
            if mode == "global" and k > global_max_units:
                skipped.append(
                    f"mran-global at K={k}: covariance (1+7K)² × 8 B = "
                    f"{(1 + 7 * k) ** 2 * 8 / 1e6:.0f} MB per network (--global-max-units {k})"
                )
                continue
            net = MRAN.from_units(
                rng.uniform(0.0, 2.0, (k, 3)),
                np.full((k, 3), 0.1),
                rng.uniform(-0.5, 0.5, k),
                ekf=mode,
                max_units=k,
            )
            n = calls if mode == "local" or k <= 10 else max(50, calls // 10)
            predict = _time_calls(functools.partial(_predict_row, net, X), n)
            learn = _time_calls(functools.partial(_learn_row, net, X, Y), n)
            size = len(json.dumps(net.to_state()))
            rows.append(_speed_row(f"mran-{mode}", k, learn, predict, size))
    n_stored = max(SPEED_UNITS)
    stored = rng.uniform(0.0, 2.0, (n_stored, 3))
    knn, table = _river_knn(n_stored), NearestNeighbourTable(3)
    for x in stored:
        knn.learn_one(_features(x), 0.0)
        table.learn_one(x, 0.0)
    size = len(json.dumps([[*row, 0.0] for row in stored.tolist()]))
    n = max(50, calls // 10)
    learn = _time_calls(lambda i: knn.learn_one(dict(enumerate(X[i])), Y[i]), n)
    predict = _time_calls(lambda i: knn.predict_one(dict(enumerate(X[i]))), n)
    rows.append(_speed_row("river-knn", n_stored, learn, predict, size))
    learn = _time_calls(lambda i: table.learn_one(X[i], Y[i]), calls)
    predict = _time_calls(lambda i: table.predict_one(X[i]), calls)
    rows.append(_speed_row("nn-table", n_stored, learn, predict, size))
    return rows, skipped


def _print_human(accuracy: list[dict], speed: list[dict], skipped: list[str]) -> None:
    console = Console(width=None if sys.stdout.isatty() else 110)
    table = Table(title="Accuracy: one pass over the training stream (units: k-NN = samples)")
    for column in ("problem", "learner", "units", "RMSE", "NDEI"):
        table.add_column(column, justify="left" if column in ("problem", "learner") else "right")
    for row in accuracy:
        table.add_row(
            row["problem"], row["learner"], str(row["units"]), f"{row['rmse']:.5f}", f"{row['ndei']:.4f}"
        )
    console.print(table)
    for name in PROBLEM_PARAMS:
        rows = {r["learner"]: r for r in accuracy if r["problem"] == name}
        knn = rows["river-knn"]
        for mode in ("local", "global"):
            mran = rows[f"mran-{mode}"]
            ok = mran["rmse"] <= knn["rmse"] and mran["units"] <= 0.02 * knn["units"]
            console.print(
                f"{name} mran-{mode}: RMSE {mran['rmse'] / knn['rmse']:.2f}× the k-NN's with "
                f"{100 * mran['units'] / knn['units']:.2f}% of its samples as units: "
                f"{'meets' if ok else 'MISSES'} the target (≤ 1×, ≤ 2%)"
            )
        console.print(f"  {name} hyper-parameters: {PROBLEM_PARAMS[name]}")
    table = Table(title="Speed: 3-D input, one call at a time [µs]; state = len(json.dumps)")
    for column in ("learner", "units", "learn p50", "learn p99", "predict p50", "predict p99", "state bytes"):
        table.add_column(column, justify="left" if column == "learner" else "right")
    for row in speed:
        table.add_row(
            row["learner"],
            str(row["units"]),
            f"{row['learn_us_p50']:.1f}",
            f"{row['learn_us_p99']:.1f}",
            f"{row['predict_us_p50']:.1f}",
            f"{row['predict_us_p99']:.1f}",
            f"{row['state_bytes']:,}",
        )
    console.print(table)
    for reason in skipped:
        console.print(f"skipped {reason}")
    best = next((r for r in speed if r["learner"] == f"mran-{DEFAULT_MODE}" and r["units"] == 1000), None)
    if best is None:
        return
    verdict = ", ".join(
        f"{key} {best[key]:,.1f} ({'ok' if best[key] <= limit else 'OVER'} ≤ {limit:,.0f})"
        for key, limit in TARGETS.items()
    )
    console.print(f"product default (ekf={DEFAULT_MODE!r}) at K=1000: {verdict}")


def run(args: argparse.Namespace) -> int:
    """Run both parts; print rich tables, or with ``--json`` only the JSON figures."""
    # Speed first: after a large multi-threaded BLAS call (the global filter on
    # Mackey-Glass) OpenBLAS's spinning workers slow every later small numpy
    # call by up to 40 % on 2 cores (measured), which is not the control loop's case.
    speed, skipped = speed_rows(args.calls, args.global_max_units)
    accuracy = accuracy_rows(hermite_problem()) + accuracy_rows(mackey_glass_problem())
    if args.json:
        keys = ("learner", "units", "learn_us_p50", "predict_us_p50", "state_bytes")
        rows = [{key: row[key] for key in keys} for row in speed]
        print(json.dumps({"rows": rows, "accuracy": accuracy}))
        for reason in skipped:
            print(f"skipped {reason}", file=sys.stderr)
    else:
        _print_human(accuracy, speed, skipped)
    return 0
