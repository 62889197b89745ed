"""The study's memories behave as Algorithm 1 expects of calc and train."""

from __future__ import annotations

import numpy as np
import pytest

from app.experiments.learners import KNNMemory, NoLearning, SharedMemory, TableMemory, learner_factories

P = np.array([1.9, 0.1, 1.0])  # [m]
FAR = np.array([1.9, -0.5, 0.7])  # [m]


def teach(memory, operator, tool, p, offset, steps=60):
    rng = np.random.default_rng(0)
    for _ in range(steps):
        q = p + rng.normal(0.0, 5e-5, 3)
        err = float(np.clip(offset - memory.calc(operator, tool, q), -0.02, 0.02))
        if abs(err) > 0.002:
            memory.train(operator, tool, q, err)


@pytest.mark.parametrize("make", [lambda: TableMemory(3, {"kappa": 0.4, "first_width": 0.2}), KNNMemory])
def test_a_table_memory_keeps_operators_and_tools_apart(make):
    memory = make()
    assert memory.calc("ada", "gripper", P) == 0.0
    teach(memory, "ada", "gripper", P, -0.3)
    assert memory.calc("ada", "gripper", P) < -0.03
    assert memory.calc("bo", "gripper", P) == 0.0
    assert memory.calc("ada", "inspection_probe", P) == 0.0


def test_mran_memory_takes_the_correction_where_it_is_taught():
    memory = TableMemory(3, {"kappa": 0.4, "first_width": 0.2})
    teach(memory, "ada", "gripper", P, -0.3)
    assert memory.calc("ada", "gripper", P) == pytest.approx(-0.3, abs=0.02)
    assert memory.calc("ada", "gripper", FAR) == pytest.approx(0.0, abs=1e-3)


def test_knn_memory_takes_a_correction_slowly():
    """Each new target calc(p) + err is averaged with 4 older samples at the same place,
    so at a standing position the k-NN's answer grows only about logarithmically."""
    memory = KNNMemory()
    teach(memory, "ada", "gripper", P, -0.3)
    assert -0.2 < memory.calc("ada", "gripper", P) < -0.03


def test_shared_memory_gives_everyone_the_same_answer():
    memory = SharedMemory({"kappa": 0.4, "first_width": 0.2})
    teach(memory, "ada", "gripper", P, -0.3)
    assert memory.calc("bo", "inspection_probe", P) == memory.calc("ada", "gripper", P) != 0.0


def test_no_learning_keeps_the_adjustment_only_while_the_gr_stays():
    memory = NoLearning()
    teach(memory, "ada", "gripper", P, -0.3)
    assert memory.calc("ada", "gripper", FAR) == pytest.approx(-0.3, abs=0.02)  # a manual zoom
    memory.start_visit()
    assert memory.calc("ada", "gripper", P) == 0.0


def test_every_preset_gives_both_ekf_modes_a_shared_memory_and_the_baselines():
    names = list(learner_factories(["paper", "product"]))
    assert names == [
        "M-RAN local [paper]",
        "M-RAN global [paper]",
        "shared M-RAN [paper]",
        "M-RAN local [product]",
        "M-RAN global [product]",
        "shared M-RAN [product]",
        "k-NN table (river)",
        "no learning",
    ]
    assert learner_factories(["product"])["M-RAN global [product]"]().network("a", "b").ekf == "global"
