"""Contract checks every M-RAN mode must pass, in the style of river's estimator checks."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from app.learning import MRAN

MODES = ["local", "global"]


def random_stream(seed: int, n: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """Positions in a 2 m box and a smooth target with a few bumps [m]."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(0.0, 2.0, (n, 3))
    y = 0.5 * np.sin(3 * X[:, 0]) * np.cos(2 * X[:, 1]) + 0.1 * X[:, 2]
    return X, y


def trained(mode: str, seed: int = 0, **params) -> MRAN:
    net = MRAN(3, ekf=mode, **params)
    X, y = random_stream(seed)
    for x, target in zip(X, y, strict=True):
        net.learn_one(x, target)
    return net


@pytest.mark.parametrize("mode", MODES)
def test_empty_network_predicts_exactly_zero(mode):
    net = MRAN(3, ekf=mode)
    rng = np.random.default_rng(1)
    for x in rng.uniform(-10, 10, (50, 3)):
        assert net.predict_one(x) == 0.0
    assert np.all(net.predict_many(rng.uniform(-10, 10, (20, 3))) == 0.0)
    assert net.n_units == 0


@pytest.mark.parametrize("mode", MODES)
def test_learn_one_does_not_mutate_its_inputs(mode):
    net = trained(mode)
    x_list = [0.4, 1.1, 0.7]
    x_array = np.array([1.3, 0.2, 0.9])
    x_tuple = (0.1, 0.1, 0.1)
    before = (list(x_list), x_array.copy(), tuple(x_tuple))
    net.learn_one(x_list, 0.3)
    net.learn_one(x_array, -0.2)
    net.learn_error(x_tuple, 0.05)
    net.predict_one(x_array)
    net.predict_many(x_array[None])
    assert x_list == before[0]
    assert np.array_equal(x_array, before[1])
    assert x_tuple == before[2]


@pytest.mark.parametrize("mode", MODES)
def test_state_round_trip_through_json_predicts_identically(mode):
    net = trained(mode)
    assert net.n_units > 3
    state = net.to_state()
    restored = MRAN.from_state(json.loads(json.dumps(state)))
    X = np.random.default_rng(2).uniform(0.0, 2.0, (200, 3))
    assert [restored.predict_one(x) for x in X] == [net.predict_one(x) for x in X]
    assert restored.params() == net.params()
    assert json.dumps(restored.to_state()) == json.dumps(state)
    # The learned state is complete: both keep learning identically.
    Xn, yn = random_stream(seed=7, n=100)
    for x, target in zip(Xn, yn, strict=True):
        net.learn_one(x, target)
        restored.learn_one(x, target)
    assert json.dumps(restored.to_state()) == json.dumps(net.to_state())


@pytest.mark.parametrize("mode", MODES)
def test_state_is_json_safe_with_a_format_version(mode):
    state = trained(mode).to_state()
    text = json.dumps(state, allow_nan=False)
    assert json.loads(text)["version"] == 1
    assert state["format"] == "mran"
    assert state["params"]["ekf"] == mode


@pytest.mark.parametrize("mode", MODES)
def test_seeded_runs_repeat_exactly(mode):
    first, second = trained(mode, seed=3), trained(mode, seed=3)
    assert json.dumps(first.to_state()) == json.dumps(second.to_state())
    assert json.dumps(trained(mode, seed=4).to_state()) != json.dumps(first.to_state())


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("learn_bias", [False, True])
def test_an_ekf_step_reduces_the_error_at_the_trained_sample(mode, learn_bias):
    net = trained(mode, learn_bias=learn_bias)
    rng = np.random.default_rng(5)
    centres = net.units().centres
    for _ in range(20):
        # Close to a unit (so no growth) but off its centre (so μ and σ move too).
        x = centres[rng.integers(len(centres))] + rng.uniform(-0.02, 0.02, 3)
        y = net.predict_one(x) + rng.choice([-1, 1]) * rng.uniform(0.01, 0.2)
        units_before = net.n_units
        error_before = abs(y - net.predict_one(x))
        net.learn_one(x, y)
        assert net.n_units == units_before
        assert abs(y - net.predict_one(x)) < error_before


@pytest.mark.parametrize("mode", MODES)
def test_predict_many_agrees_with_predict_one(mode):
    net = trained(mode)
    X = np.random.default_rng(6).uniform(0.0, 2.0, (500, 3))
    expected = np.array([net.predict_one(x) for x in X])
    np.testing.assert_allclose(net.predict_many(X), expected, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("mode", MODES)
def test_hyper_parameters_are_stored_verbatim(mode):
    net = MRAN(3, ekf=mode, epsilon=0.25, kappa=0.3, max_units=9)
    assert (net.n_inputs, net.ekf, net.epsilon, net.kappa, net.max_units) == (3, mode, 0.25, 0.3, 9)
    assert net.q == 0.4 and net.e_min == 0.008 and net.e_rms_min == 0.008  # Table 1
    assert MRAN(**net.params()).params() == net.params()
    assert "epsilon=0.25" in repr(net)


@pytest.mark.parametrize("mode", MODES)
def test_copy_is_independent_and_clone_is_empty(mode):
    net = trained(mode)
    twin = net.copy()
    fresh = net.clone()
    state = json.dumps(net.to_state())
    twin.learn_one([1.0, 1.0, 1.0], 5.0)
    assert json.dumps(net.to_state()) == state
    assert fresh.n_units == 0 and fresh.params() == net.params()
    assert copy.deepcopy(net).predict_one([1.0, 1.0, 1.0]) == net.predict_one([1.0, 1.0, 1.0])


@pytest.mark.parametrize("mode", MODES)
def test_units_are_copies_with_the_right_shapes(mode):
    net = trained(mode)
    units = net.units()
    k = net.n_units
    assert units.centres.shape == (k, 3) and units.widths.shape == (k, 3)
    assert units.weights.shape == (k,)
    assert np.all(units.widths > 0)
    units.centres[:] = 99.0
    assert not np.any(net.units().centres == 99.0)


@pytest.mark.parametrize("mode", MODES)
def test_covariance_is_symmetric_positive_definite_after_learning(mode):
    net = trained(mode)
    P = net.covariance()
    blocks = P[None] if mode == "global" else P
    assert np.array_equal(blocks, np.swapaxes(blocks, 1, 2))
    assert np.linalg.eigvalsh(blocks).min() > 0.0
    expected = (7 * net.n_units,) * 2 if mode == "global" else (net.n_units, 7, 7)
    assert P.shape == expected
