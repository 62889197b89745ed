"""Growth (7)-(12), each criterion alone, the ε schedule, the unit bound and pruning."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.learning import MRAN

MODES = ["local", "global"]
ORIGIN = [0.0, 0.0, 0.0]
FAR = [1.0, 0.0, 0.0]  # 1 m from the unit at the origin: (7) holds with ε = 0.4
NEAR = [0.1, 0.0, 0.0]  # 0.1 m: (7) fails


def one_unit(mode: str, **params) -> MRAN:
    """A network with one unit at the origin, weight 0.5, width 0.1 m."""
    return MRAN.from_units([ORIGIN], [[0.1] * 3], [0.5], ekf=mode, window=4, **params)


def fill_window(net: MRAN, error: float) -> None:
    """Fill the RMS window with ``error`` using samples that fail (7) (no growth)."""
    for _ in range(net.window):
        net.learn_error(NEAR, error)
    assert net.n_units == 1


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("error", [0.5, -0.5])
def test_a_sample_meeting_all_three_criteria_adds_a_unit_with_10_to_12(mode, error):
    net = one_unit(mode)
    fill_window(net, 0.5)  # EKF steps: the unit at the origin has moved a little
    nearest = net.units().centres[0]
    net.learn_error(FAR, error)
    assert net.n_units == 2
    units = net.units()
    assert units.weights[1] == error  # (10): α = e_n, also for a negative correction
    assert units.centres[1].tolist() == FAR  # (11)
    distance = np.linalg.norm(np.array(FAR) - nearest)
    assert np.all(units.widths[1] == 0.1 * distance)  # (12): κ‖x − μ_nr‖ in every dimension


@pytest.mark.parametrize("mode", MODES)
def test_failing_only_the_distance_criterion_7_adds_no_unit(mode):
    net = one_unit(mode)
    fill_window(net, 0.5)
    net.learn_error([0.39, 0.0, 0.0], 0.5)  # |e|, e_rms large; 0.39 m < ε
    assert net.n_units == 1


@pytest.mark.parametrize("mode", MODES)
def test_failing_only_the_error_criterion_8_adds_no_unit(mode):
    net = one_unit(mode)
    fill_window(net, 0.5)  # e_rms ≈ 0.43 after the next sample, far above 0.008
    net.learn_error(FAR, 0.008)  # |e| = e_min is not > e_min
    net.learn_error(FAR, -0.007)
    assert net.n_units == 1
    net.learn_error(FAR, 0.0081)  # control: the same sample with |e| just above e_min grows
    assert net.n_units == 2


@pytest.mark.parametrize("mode", MODES)
def test_failing_only_the_rms_criterion_9_adds_no_unit(mode):
    net = one_unit(mode)
    fill_window(net, 0.0)
    # |e| = 0.01 > e_min, far away, but e_rms = sqrt(0.01²/4) = 0.005 < 0.008.
    net.learn_error(FAR, 0.01)
    assert net.n_units == 1
    # control: with e_rms above its threshold (window of 4: 0.01, 0.01 → 0.0071,
    # then 0.0087), the same sample grows a unit
    net.learn_error(FAR, 0.01)
    assert net.n_units == 1
    net.learn_error(FAR, 0.01)
    assert net.n_units == 2


@pytest.mark.parametrize("mode", MODES)
def test_rms_window_counts_unseen_samples_as_zero(mode):
    net = MRAN(3, ekf=mode, window=10)
    net.learn_error(ORIGIN, 0.02)  # e_rms = 0.02/sqrt(10) = 0.0063: filtered as a wildpoint
    assert net.n_units == 0
    net.learn_error(ORIGIN, 0.02)  # e_rms = 0.02·sqrt(2/10) = 0.0089 > 0.008
    assert net.n_units == 1
    assert net.predict_one(ORIGIN) == 0.02


@pytest.mark.parametrize("mode", MODES)
def test_first_unit_width_is_the_documented_parameter(mode):
    default = MRAN(3, ekf=mode, window=1)
    default.learn_error(ORIGIN, 0.3)
    assert np.allclose(default.units().widths, 0.1 * 0.4)  # κ·ε
    chosen = MRAN(3, ekf=mode, window=1, first_width=0.25)
    chosen.learn_error(ORIGIN, 0.3)
    assert np.allclose(chosen.units().widths, 0.25)


@pytest.mark.parametrize("mode", MODES)
def test_max_units_bounds_growth(mode):
    net = MRAN(3, ekf=mode, window=1, max_units=2)
    for i in range(5):
        net.learn_error([float(i), 0.0, 0.0], 0.5)
    assert net.n_units == 2


@pytest.mark.parametrize("mode", MODES)
def test_epsilon_decays_from_epsilon_max_to_epsilon_min_when_enabled(mode):
    gamma, eps_min = 0.9, 0.1
    net = one_unit(mode, epsilon=0.4, epsilon_decay=gamma, epsilon_min=eps_min)
    fill_window(net, 0.5)  # 4 samples seen: ε_4 = 0.4·0.9⁴ = 0.26
    x = net.units().centres[0] + [0.3, 0.0, 0.0]
    net.learn_error(x, 0.5)
    assert net.n_units == 2  # 0.3 m > 0.26 m
    fixed = one_unit(mode, epsilon=0.4)
    fill_window(fixed, 0.5)
    fixed.learn_error(fixed.units().centres[0] + [0.3, 0.0, 0.0], 0.5)
    assert fixed.n_units == 1  # the paper's fixed ε = 0.4 m
    n_floor = math.ceil(math.log(eps_min / 0.4) / math.log(gamma))
    late = one_unit(mode, epsilon=0.4, epsilon_decay=gamma, epsilon_min=eps_min)
    for _ in range(n_floor + 5):
        late.learn_error(NEAR, 0.5)
    late.learn_error(late.units().centres[0] + [0.09, 0.0, 0.0], 0.5)  # 0.09 m < ε_min
    assert late.n_units == 1
    late.learn_error(late.units().centres[0] + [0.11, 0.0, 0.0], 0.5)  # 0.11 m > ε_min
    assert late.n_units == 2


def two_far_units(mode: str, **params) -> MRAN:
    return MRAN.from_units([ORIGIN, [2.0, 0.0, 0.0]], [[0.2] * 3] * 2, [0.5, 0.5], ekf=mode, **params)


@pytest.mark.parametrize("mode", MODES)
def test_pruning_removes_an_idle_unit_only_when_enabled(mode):
    pruned = two_far_units(mode, prune=True, prune_window=5, prune_threshold=0.01)
    kept = two_far_units(mode)
    for step in range(5):
        assert pruned.n_units == 2, step
        for net in (pruned, kept):
            net.learn_error([0.01, 0.0, 0.0], 0.001)  # only the unit at the origin responds
    assert pruned.n_units == 1
    assert pruned.units().centres[0, 0] == pytest.approx(0.0, abs=0.05)
    assert kept.n_units == 2
    for _ in range(200):
        kept.learn_error([0.01, 0.0, 0.0], 0.001)
    assert kept.n_units == 2
    P = pruned.covariance()
    assert P.shape == ((7, 7) if mode == "global" else (1, 7, 7))


@pytest.mark.parametrize("mode", MODES)
def test_pruning_spares_a_unit_that_responds_again(mode):
    net = two_far_units(mode, prune=True, prune_window=5)
    for _ in range(4):
        net.learn_error([0.01, 0.0, 0.0], 0.001)
    net.learn_error([2.01, 0.0, 0.0], 0.001)  # the far unit answers: its count restarts
    for _ in range(4):
        net.learn_error([0.01, 0.0, 0.0], 0.001)
    assert net.n_units == 2
