"""The M-RAN as a river regressor: river's own estimator checks, and the same network."""

from __future__ import annotations

import pytest
from river import checks

from app.learning.mran import MRAN
from app.learning.river_regressor import MRANRegressor


@pytest.mark.parametrize("params", list(MRANRegressor._unit_test_params()), ids=["paper", "product-global"])
def test_river_estimator_checks_pass(params):
    checks.check_estimator(MRANRegressor(**params))


def test_it_is_the_paper_network_on_sorted_features():
    model, net = MRANRegressor(), MRAN(2)
    samples = [({"b": 0.1 * i, "a": 0.05 * i}, (-1) ** i * 0.02 * i) for i in range(40)]
    for x, y in samples:
        model.learn_one(x, y)
        net.learn_one([x["a"], x["b"]], y)
    assert model.n_units == net.n_units > 1
    for x, _ in samples:
        assert model.predict_one(x) == net.predict_one([x["a"], x["b"]])


def test_a_missing_feature_reads_as_zero_and_a_new_one_is_ignored():
    model = MRANRegressor()
    model.learn_one({"a": 0.0, "b": 0.0}, 0.5)
    assert model.predict_one({"a": 0.0}) == model.predict_one({"a": 0.0, "b": 0.0, "c": 9.0}) == 0.5
