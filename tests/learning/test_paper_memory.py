"""The paper's experiment without a robot (sections 5.2-5.4, Algorithm 1, Tables 2-3).

A given operator and tool; the operation robot's wrist visits B and C on the
process structure and A, an overview point. The emulated operator, as in
Algorithm 1, pushes the joystick (j = ±1, full deflection) while the zoom is
more than one step from the preferred offset and eases off for the last step;
the memory trains while |err| > errThreshold. Offsets in metres.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.learning import PreferenceMemory

MAX_CHANGE = 0.02  # [m] per tick at full joystick deflection
ERR_THRESHOLD = 0.001  # [m]
B = np.array([1.2, 0.3, 0.8])  # [m] measurement point on the process structure
C = np.array([1.2, -0.4, 0.8])  # [m] 0.7 m from B
A = np.array([0.8, 0.0, 1.5])  # [m] overview point, 0.86 m from B, 0.90 m from C
TAUGHT = {"B": -0.5, "C": -0.5, "A": 0.4}  # [m] the operator's preferred offsets
POINTS = {"B": B, "C": C, "A": A}
KEY = ("operator-1", "laser-vibrometer")


def move(memory: PreferenceMemory, start: np.ndarray, goal: np.ndarray) -> list[float]:
    """The robot moves without operator input: the zoom is read, never trained."""
    path = np.linspace(start, goal, 50)
    return [memory.calc(*KEY, p) for p in path]


def teach(memory: PreferenceMemory, p: np.ndarray, preferred: float, rng, jitter: float) -> int:
    """Algorithm 1 until the operator is satisfied; returns the number of trained ticks."""
    for trained in range(2000):
        p_measured = p + rng.uniform(-jitter, jitter, 3)  # the robot holds its position
        zoom = memory.calc(*KEY, p_measured)  # offset from the nominal zoom distance
        j = float(np.clip((preferred - zoom) / MAX_CHANGE, -1.0, 1.0))
        desired = zoom + j * MAX_CHANGE
        err = desired - zoom
        if abs(err) <= ERR_THRESHOLD:
            return trained
        memory.train(*KEY, p_measured, err)
    raise AssertionError("the operator was never satisfied")


def near(p: np.ndarray, rng, n: int = 100, radius: float = 0.005) -> np.ndarray:
    """The point itself and n points at exactly ``radius`` [m] from it (the worst case)."""
    directions = rng.normal(size=(n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return np.vstack([p, p + radius * directions])


def assert_remembers(memory: PreferenceMemory, names: str, rng) -> None:
    for name in names:
        values = np.array([memory.calc(*KEY, p) for p in near(POINTS[name], rng)])
        relative = np.abs(values - TAUGHT[name]) / abs(TAUGHT[name])
        assert relative.max() < 0.03, (name, values.min(), values.max())


CASES = [
    ({"ekf": "local"}, 0.0),
    ({"ekf": "global"}, 0.0),
    ({"ekf": "local"}, 0.0005),  # the robot holds its position within ±0.5 mm
    ({"ekf": "global"}, 0.0005),
    # The literal P0·I and Q·I of the paper: fine while the robot is still (with
    # position noise it loses the place, hence the default width_scaled=True).
    ({"ekf": "local", "width_scaled": False}, 0.0),
    ({"ekf": "global", "width_scaled": False}, 0.0),
]


@pytest.mark.parametrize(("params", "jitter"), CASES, ids=lambda case: repr(case))
def test_memory_learns_and_keeps_the_preferences_at_b_c_and_a(params, jitter):
    rng = np.random.default_rng(11)
    memory = PreferenceMemory(params=params)  # Table 1 for everything else
    # (1) start at A: the 0-state, nothing learned (Table 2)
    assert memory.calc(*KEY, A) == 0.0
    # (2) A → B, the operator zooms in
    assert move(memory, A, B) == [0.0] * 50
    ticks_b = teach(memory, B, TAUGHT["B"], rng, jitter)
    # (3) B → C, the operator zooms in again
    move(memory, B, C)
    ticks_c = teach(memory, C, TAUGHT["C"], rng, jitter)
    assert ticks_b > 20 and ticks_c > 20  # 0.5 m at ≤ 0.02 m per tick
    # (4) C → near B: retrieved from memory
    move(memory, C, B)
    assert_remembers(memory, "BC", rng)
    before_a = {name: memory.calc(*KEY, POINTS[name]) for name in "BC"}
    # (5) B → near A, the operator zooms out for the overview
    move(memory, B, A)
    teach(memory, A, TAUGHT["A"], rng, jitter)
    # (6) A → near C and (7) C → near A: everything retrieved
    assert_remembers(memory, "ABC", rng)
    for name in "BC":  # teaching A did not move B or C
        after = memory.calc(*KEY, POINTS[name])
        assert abs(after - before_a[name]) < 0.03 * abs(TAUGHT[name])
    # One unit per place: κ = 0.1 gives widths of 4-9 cm, far apart places do not mix.
    assert memory.network(*KEY).n_units == 3
    assert abs(memory.calc(*KEY, (B + C) / 2)) < 1e-6


def test_an_empty_memory_returns_exactly_zero_everywhere():
    memory = PreferenceMemory()
    grid = np.stack(np.meshgrid(*[np.linspace(-3, 3, 9)] * 3), axis=-1).reshape(-1, 3)
    assert all(memory.calc(*KEY, p) == 0.0 for p in grid)
    assert memory.network(*KEY).predict_many(grid).tolist() == [0.0] * len(grid)
    assert memory.keys() == []


def test_teaching_one_operator_leaves_another_at_zero():
    rng = np.random.default_rng(3)
    memory = PreferenceMemory()
    teach(memory, B, TAUGHT["B"], rng, 0.0)
    assert memory.calc("operator-2", KEY[1], B) == 0.0
    assert memory.calc(KEY[0], "gripper", B) == 0.0
