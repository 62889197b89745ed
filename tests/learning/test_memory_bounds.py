"""Bounds on what a memory may be: hyper-parameters within sane limits (no overflow on
an integer such as 10**400), state numbers within range, and a unit cap per memory that
learning respects (the network stops growing and says so)."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from app.learning import MRAN, MRANError, PreferenceMemory
from app.learning.preference_memory import GLOBAL_EKF_MAX_UNITS

HUGE = 10**400  # math.isfinite(10**400) raises OverflowError


@pytest.mark.parametrize(
    "name",
    [
        "epsilon",
        "e_min",
        "q",
        "kappa",
        "r",
        "p0",
        "bias",
        "first_width",
        "min_width",
        "epsilon_decay",
        "active_response",
    ],
)
@pytest.mark.parametrize("value", [HUGE, -HUGE, 1e101])
def test_huge_numbers_as_parameters_are_refused_not_overflowed(name, value):
    with pytest.raises(MRANError, match=name):
        MRAN(3, **{name: value})


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("window", HUGE),
        ("window", 10_001),
        ("n_active", 65),
        ("prune_window", HUGE),
        ("max_units", HUGE),
        ("n_inputs", 1001),
    ],
)
def test_counts_that_set_the_cost_of_a_step_are_bounded(name, value):
    with pytest.raises(MRANError, match=name):
        MRAN(**{"n_inputs": 3, name: value})


def test_the_bounds_still_admit_the_product_values():
    MRAN(3, window=10_000, n_active=64, max_units=2000, bias=1e100, q=1e-12)


def _trained_state() -> dict:
    net = MRAN(3, epsilon=0.01, first_width=0.1)
    rng = np.random.default_rng(1)
    for _ in range(30):
        net.learn_one(rng.uniform(0, 1, 3), float(rng.uniform(-0.5, 0.5)))
    return net.to_state()


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("weights", HUGE),
        ("centres", HUGE),
        ("widths", HUGE),
        ("weights", 1e300),
        ("n_seen", HUGE),
        ("n_seen", 2**63),
    ],
)
def test_huge_numbers_in_a_state_are_refused_with_an_mran_error(field, value):
    state = _trained_state()
    learned = state["state"]
    if field == "n_seen":
        learned["n_seen"] = value
    elif field == "weights":
        learned["weights"][0] = value
    else:
        learned[field][0][0] = value
    with pytest.raises(MRANError, match=field):
        MRAN.from_state(state)


def test_a_huge_parameter_in_a_state_is_refused():
    state = _trained_state()
    state["params"]["kappa"] = HUGE
    with pytest.raises(MRANError, match="kappa"):
        MRAN.from_state(state)


def _teach_everywhere(memory: PreferenceMemory, samples: int, seed: int = 2) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(samples):
        memory.train("ada", "gripper", rng.uniform([1.8, -0.55, 0.6], [2.05, 0.55, 1.45]), -0.02)


def test_learning_stops_growing_at_the_cap_and_says_so(caplog):
    memory = PreferenceMemory(3, {"epsilon": 0.01, "kappa": 0.4, "first_width": 0.05}, max_units=12)
    with caplog.at_level(logging.WARNING, logger="app.learning.preference_memory"):
        _teach_everywhere(memory, 400)
    assert memory.n_units("ada", "gripper") == 12
    assert memory.is_full("ada", "gripper")
    full = [r for r in caplog.records if "is full" in r.getMessage()]
    assert len(full) == 1 and "ada" in full[0].getMessage() and "12 units" in full[0].getMessage()
    revision = memory.revision("ada", "gripper")
    before = memory.calc("ada", "gripper", [1.9, 0.0, 1.0])
    _teach_everywhere(memory, 50, seed=3)
    assert memory.n_units("ada", "gripper") == 12, "still 12: corrections adjust the units"
    assert memory.revision("ada", "gripper") == revision + 50
    assert memory.calc("ada", "gripper", [1.9, 0.0, 1.0]) != before


def test_without_a_cap_the_same_teaching_grows_past_it():
    memory = PreferenceMemory(3, {"epsilon": 0.01, "kappa": 0.4, "first_width": 0.05})
    _teach_everywhere(memory, 400)
    assert memory.n_units("ada", "gripper") > 12
    assert not memory.is_full("ada", "gripper")


def test_a_loaded_network_gets_the_cap_of_the_memory():
    unbounded = MRAN(3, epsilon=0.01, kappa=0.4, first_width=0.05)  # max_units None
    memory = PreferenceMemory(3, {"epsilon": 0.01, "kappa": 0.4, "first_width": 0.05}, max_units=12)
    memory.load("ada", "gripper", unbounded.to_state())
    _teach_everywhere(memory, 400)
    assert memory.n_units("ada", "gripper") == 12
    assert memory.network("ada", "gripper").max_units == 12


def test_a_loaded_network_above_the_cap_keeps_its_units_but_never_grows():
    big = MRAN.from_units(
        np.random.default_rng(0).uniform(0, 2, (20, 3)), np.full((20, 3), 0.1), np.zeros(20), epsilon=0.01
    )
    memory = PreferenceMemory(3, {"epsilon": 0.01}, max_units=12)
    memory.load("ada", "gripper", big.to_state())
    _teach_everywhere(memory, 100)
    assert memory.n_units("ada", "gripper") == 20


def test_a_global_ekf_network_is_held_to_its_own_smaller_bound():
    memory = PreferenceMemory(3, {"ekf": "global"}, max_units=2000)
    assert memory.unit_bound(memory.network("a", "b")) == GLOBAL_EKF_MAX_UNITS
    assert memory.params["max_units"] == GLOBAL_EKF_MAX_UNITS
