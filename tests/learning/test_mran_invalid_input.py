"""Bad input is refused with an MRANError, and a refused call changes nothing."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from app.learning import MRAN, MRANError
from app.learning.packed_symmetric import pack

MODES = ["local", "global"]

BAD_X = [
    [0.1, 0.2],  # too short
    [0.1, 0.2, 0.3, 0.4],  # too long
    0.5,  # a scalar
    [[0.1, 0.2, 0.3]],  # nested
    [0.1, float("nan"), 0.3],
    [0.1, float("inf"), 0.3],
    [-float("inf"), 0.2, 0.3],
    [1e200, 0.2, 0.3],  # finite, but its square overflows
    ["a", 0.2, 0.3],
    None,
]
BAD_Y = [float("nan"), float("inf"), -float("inf"), -1e200, "0.1", None, [0.1]]


def trained(mode: str) -> MRAN:
    net = MRAN(3, ekf=mode, window=2)
    rng = np.random.default_rng(0)
    for x in rng.uniform(0.0, 2.0, (60, 3)):
        net.learn_one(x, float(np.sin(x.sum())))
    assert net.n_units >= 2
    return net


def frozen(net: MRAN) -> str:
    return json.dumps(net.to_state())


def test_the_error_family_is_a_value_error():
    assert issubclass(MRANError, ValueError)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("x", BAD_X, ids=repr)
def test_bad_x_is_refused_by_learning_and_prediction(mode, x):
    net = trained(mode)
    before = frozen(net)
    with pytest.raises(MRANError):
        net.learn_one(x, 0.1)
    with pytest.raises(MRANError):
        net.learn_error(x, 0.1)
    with pytest.raises(MRANError):
        net.predict_one(x)
    assert frozen(net) == before


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("y", BAD_Y, ids=repr)
def test_bad_target_or_error_is_refused(mode, y):
    net = trained(mode)
    before = frozen(net)
    with pytest.raises(MRANError):
        net.learn_one([0.1, 0.2, 0.3], y)
    with pytest.raises(MRANError):
        net.learn_error([0.1, 0.2, 0.3], y)
    assert frozen(net) == before


@pytest.mark.parametrize(
    "X", [np.zeros((4, 2)), np.zeros(3), [[0.0, 0.0, float("nan")]], [["a", 1, 2]]], ids=repr
)
def test_bad_batches_are_refused_by_predict_many(X):
    with pytest.raises(MRANError):
        trained("local").predict_many(X)


@pytest.mark.parametrize(
    ("name", "value", "hint"),
    [
        ("ekf", "kalman", "['global', 'local']"),
        ("kappa", 0.0, "> 0"),
        ("epsilon", float("nan"), ">= 0"),
        ("q", -0.1, ">= 0"),
        ("window", 0, ">= 1"),
        ("window", 2.5, "integer"),
        ("learn_bias", "yes", "True or False"),
        ("first_width", -1.0, "> 0"),
        ("epsilon_decay", 1.5, "(0, 1]"),
        ("max_units", -1, ">= 0"),
        ("min_width", 0.0, ">= 1e-12"),
        ("min_width", 1e-300, ">= 1e-12"),
    ],
)
def test_bad_hyper_parameters_are_refused_with_the_valid_range(name, value, hint):
    with pytest.raises(MRANError, match=name) as refused:
        MRAN(3, **{name: value})
    assert hint in str(refused.value)


@pytest.mark.parametrize("n_inputs", [0, -1, 2.0, True, "3"])
def test_bad_input_dimension_is_refused(n_inputs):
    with pytest.raises(MRANError, match="n_inputs"):
        MRAN(n_inputs)


def corrupt(state: dict, path: tuple, value=None, delete: bool = False) -> dict:
    bad = copy.deepcopy(state)
    node = bad
    for key in path[:-1]:
        node = node[key]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return bad


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize(
    ("path", "value", "delete", "message"),
    [
        (("version",), None, True, "missing"),
        (("params",), None, True, "missing"),
        (("state",), None, True, "missing"),
        (("state", "widths"), None, True, "missing"),
        (("state", "covariance"), None, True, "missing"),
        (("params", "kappa"), None, True, "missing"),
        (("params", "colour"), "red", False, "unknown"),
        (("version",), 2, False, "version"),
        (("format",), "ran", False, "format"),
        (("params", "kappa"), -1.0, False, "kappa"),
        (("state", "centres"), [[0.0, 0.0]], False, "shape"),
        (("state", "weights"), [[0.1]], False, "weights"),
        (("state", "widths"), "wide", False, "widths"),
        (("state", "n_seen"), -3, False, "n_seen"),
        (("state", "bias"), float("nan"), False, "bias"),
        (("state", "squared_errors"), [0.1, 0.1, 0.1, 0.1], False, "squared_errors"),
        (("state", "squared_errors"), [-1.0], False, "negative"),
        (("state", "covariance"), {}, False, "missing"),
    ],
)
def test_malformed_states_are_refused(mode, path, value, delete, message):
    state = trained(mode).to_state()
    with pytest.raises(MRANError, match=message):
        MRAN.from_state(corrupt(state, path, value, delete))


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("width", [0.0, -0.1])
def test_states_with_non_positive_widths_are_refused(mode, width):
    state = trained(mode).to_state()
    state["state"]["widths"][1][2] = width
    with pytest.raises(MRANError, match="non-positive"):
        MRAN.from_state(state)


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("width", [1e-300, 5e-324, 0.999e-6])
def test_states_with_widths_below_min_width_are_refused(mode, width):
    """A width the network never holds (growth and its EKF steps floor widths at min_width)."""
    state = trained(mode).to_state()
    assert state["params"]["min_width"] == 1e-6
    state["state"]["widths"][0] = [width] * 3
    with pytest.raises(MRANError, match=r"'widths'.*below min_width=1e-06"):
        MRAN.from_state(state)


@pytest.mark.parametrize("mode", MODES)
def test_a_state_with_widths_at_min_width_loads_and_learns_there(mode):
    state = trained(mode).to_state()
    state["state"]["widths"][0] = [1e-6] * 3
    net = MRAN.from_state(state)
    centre = net.units().centres[0]
    before = net.predict_one(centre)
    assert np.isfinite(before)
    net.learn_error(centre, 0.1)
    assert net.predict_one(centre) > before


@pytest.mark.parametrize("mode", MODES)
def test_a_state_with_a_tiny_min_width_is_refused(mode):
    """Else tiny widths would pass as >= min_width, and make φ NaN at their centres."""
    state = trained(mode).to_state()
    state["params"]["min_width"] = 1e-300
    state["state"]["widths"][0] = [1e-300] * 3
    with pytest.raises(MRANError, match="min_width=1e-300 is invalid"):
        MRAN.from_state(state)


@pytest.mark.parametrize("mode", MODES)
def test_states_with_wrong_unit_counts_or_nan_are_refused(mode):
    state = trained(mode).to_state()
    for field in ("weights", "widths", "centres", "idle"):
        with pytest.raises(MRANError, match="shape"):
            MRAN.from_state(corrupt(state, ("state", field), state["state"][field][:-1]))
    with pytest.raises(MRANError, match="NaN"):
        MRAN.from_state(corrupt(state, ("state", "weights", 0), float("inf")))


def test_covariances_of_the_wrong_size_or_sign_are_refused():
    local = trained("local").to_state()
    short = local["state"]["covariance"]["blocks"][:-1]
    with pytest.raises(MRANError, match="blocks"):
        MRAN.from_state(corrupt(local, ("state", "covariance", "blocks"), short))
    with pytest.raises(MRANError, match="negative"):
        MRAN.from_state(corrupt(local, ("state", "covariance", "blocks", 0, 0), -1.0))
    with pytest.raises(MRANError, match="bias_variance"):
        MRAN.from_state(corrupt(local, ("state", "covariance", "bias_variance"), 1.0))
    glob = trained("global").to_state()
    packed = glob["state"]["covariance"]["packed"]
    with pytest.raises(MRANError, match="packed"):
        MRAN.from_state(corrupt(glob, ("state", "covariance", "packed"), packed[:-1]))
    with pytest.raises(MRANError, match="covariance"):  # a global state read as local
        MRAN.from_state(corrupt(glob, ("params", "ekf"), "local"))


@pytest.mark.parametrize("mode", MODES)
def test_a_covariance_that_is_not_positive_semi_definite_is_refused(mode):
    """Positive variances, but a cross-covariance no covariance can hold: R + aᵀPa could be
    negative, and the EKF's square root of it fail in the middle of a control tick."""
    net = trained(mode)
    state = net.to_state()
    # Entry 1 of a packed upper triangle is P[0, 1] (of unit 0's block, or of the whole P).
    at = ("state", "covariance", "blocks", 0, 1) if mode == "local" else ("state", "covariance", "packed", 1)
    with pytest.raises(MRANError, match="not positive semi-definite"):
        MRAN.from_state(corrupt(state, at, 1e6))
    again = MRAN.from_state(state)  # the state as learnt: a covariance up to round-off
    again.learn_error(net.units().centres[0], 0.05)
    assert np.isfinite(again.predict_one(net.units().centres[0]))


@pytest.mark.parametrize("mode", MODES)
def test_a_step_along_a_direction_where_p_is_no_covariance_is_not_taken(mode):
    """A covariance within the import check's round-off jitter, yet indefinite along the
    gradient at one input (a huge variance, a tiny R): the square root of R + aᵀPa would
    fail in a control tick. The step is not taken; the network stays as it was."""
    net = MRAN.from_units(
        np.array([[1.9, 0.0, 1.0]]), np.full((1, 3), 0.1), np.array([0.2]), ekf=mode, r=1e-12, q=0.0
    )
    x = np.array([1.95, 0.05, 1.05])
    _, d, phi = net._layer.responses(x)
    along = net._layer.gradient(0, d, phi)
    along /= np.linalg.norm(along)
    # One unit, no bias: the global P has the local block's order [α, μ, σ].
    P = 1e6 * (np.eye(7) - np.outer(along, along)) - 5e-4 * np.outer(along, along)
    state = net.to_state()
    packed = pack(P[None])[0].tolist()
    if mode == "local":
        state["state"]["covariance"]["blocks"] = [packed]
    else:
        state["state"]["covariance"]["packed"] = packed
    loaded = MRAN.from_state(json.loads(json.dumps(state)))  # within the jitter: accepted
    before = loaded.predict_one(x)
    loaded.learn_error(x, 0.01)
    assert loaded.predict_one(x) == before
    assert loaded.to_state()["state"]["covariance"] == state["state"]["covariance"]


@pytest.mark.parametrize("state", [None, [], "mran", 3])
def test_states_that_are_not_mappings_are_refused(state):
    with pytest.raises(MRANError):
        MRAN.from_state(state)


def test_from_units_refuses_bad_units():
    with pytest.raises(MRANError, match="non-positive"):
        MRAN.from_units([[0.0, 0.0, 0.0]], [[0.1, 0.0, 0.1]], [1.0])
    with pytest.raises(MRANError, match="shape"):
        MRAN.from_units([[0.0, 0.0, 0.0]], [[0.1, 0.1]], [1.0])
    with pytest.raises(MRANError, match="NaN"):
        MRAN.from_units([[0.0, float("nan"), 0.0]], [[0.1] * 3], [1.0])
    with pytest.raises(MRANError):
        MRAN.from_units([0.0, 0.0, 0.0], [0.1] * 3, [1.0])
