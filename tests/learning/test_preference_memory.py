"""The (operator, tool) table: keys, revisions, export, replacement and threads."""

from __future__ import annotations

import json
import threading

import pytest

from app.learning import MRAN, MRANError, PreferenceMemory

P = [1.2, 0.3, 0.8]  # [m]
Q = [0.2, -0.5, 1.1]  # [m]


def test_an_unknown_key_reads_zero_and_creates_nothing():
    memory = PreferenceMemory()
    assert memory.calc("ada", "vibrometer", P) == 0.0
    assert memory.revision("ada", "vibrometer") == 0
    assert memory.keys() == []
    snap = memory.snapshot("ada", "vibrometer")
    assert snap["revision"] == 0 and MRAN.from_state(snap["state"]).n_units == 0


def test_train_moves_toward_the_current_output_plus_err():
    memory = PreferenceMemory(params={"window": 1})
    memory.train("ada", "vibrometer", P, -0.02)  # grows a unit with α = err
    assert memory.calc("ada", "vibrometer", P) == -0.02
    before = memory.calc("ada", "vibrometer", P)
    memory.train("ada", "vibrometer", P, -0.02)  # EKF step toward before - 0.02
    after = memory.calc("ada", "vibrometer", P)
    assert before - 0.02 < after < before


def test_each_key_has_its_own_network_created_on_first_train():
    memory = PreferenceMemory(params={"window": 1})
    memory.train("ada", "vibrometer", P, 0.1)
    memory.train("bob", "gripper", Q, -0.1)
    assert memory.keys() == [("ada", "vibrometer"), ("bob", "gripper")]
    assert memory.calc("ada", "vibrometer", P) == 0.1
    assert memory.calc("ada", "gripper", P) == 0.0
    assert memory.calc("bob", "vibrometer", P) == 0.0
    assert memory.calc("bob", "gripper", Q) == -0.1


def test_the_revision_counts_every_change_of_a_network():
    memory = PreferenceMemory()
    for expected in range(1, 6):
        memory.train("ada", "vibrometer", P, 0.02)
        assert memory.revision("ada", "vibrometer") == expected
    memory.calc("ada", "vibrometer", P)
    assert memory.revision("ada", "vibrometer") == 5
    memory.load("ada", "vibrometer", MRAN(3).to_state())
    assert memory.revision("ada", "vibrometer") == 6
    assert memory.calc("ada", "vibrometer", P) == 0.0


def test_network_and_snapshot_are_independent_copies_at_a_revision():
    memory = PreferenceMemory(params={"window": 1})
    memory.train("ada", "vibrometer", P, 0.1)
    net = memory.network("ada", "vibrometer")
    snap = memory.snapshot("ada", "vibrometer")
    net.learn_one(Q, 5.0)
    memory.train("ada", "vibrometer", P, 0.1)
    assert snap["revision"] == 1
    assert json.loads(json.dumps(snap))["operator"] == "ada"
    assert MRAN.from_state(snap["state"]).predict_one(P) == 0.1
    assert memory.calc("ada", "vibrometer", Q) == 0.0


def test_load_replaces_one_network_after_validation():
    source = PreferenceMemory(params={"window": 1})
    source.train("ada", "vibrometer", P, 0.3)
    state = source.snapshot("ada", "vibrometer")["state"]
    memory = PreferenceMemory()
    memory.load("bob", "gripper", state)
    assert memory.calc("bob", "gripper", P) == 0.3
    assert memory.keys() == [("bob", "gripper")]
    with pytest.raises(MRANError, match="n_inputs"):
        memory.load("bob", "gripper", MRAN(2).to_state())
    broken = json.loads(json.dumps(state))
    del broken["state"]["widths"]
    with pytest.raises(MRANError, match="widths"):
        memory.load("bob", "gripper", broken)
    assert memory.calc("bob", "gripper", P) == 0.3
    assert memory.revision("bob", "gripper") == 1


@pytest.mark.parametrize(
    ("operator", "tool", "p", "err"),
    [
        ("", "vibrometer", P, 0.1),
        ("ada", None, P, 0.1),
        (7, "vibrometer", P, 0.1),
        ("ada", "vibrometer", [1.0, 2.0], 0.1),
        ("ada", "vibrometer", [1.0, float("nan"), 2.0], 0.1),
        ("ada", "vibrometer", P, float("inf")),
        ("ada", "vibrometer", P, "0.1"),
    ],
)
def test_bad_calls_are_refused_and_change_nothing(operator, tool, p, err):
    memory = PreferenceMemory(params={"window": 1})
    memory.train("ada", "vibrometer", Q, 0.1)
    before = json.dumps(memory.snapshot("ada", "vibrometer"))
    with pytest.raises(MRANError):
        memory.train(operator, tool, p, err)
    bad_read = err == 0.1  # the key or p is bad, so reading must fail too
    if bad_read:
        with pytest.raises(MRANError):
            memory.calc(operator, tool, p)
    assert memory.keys() == [("ada", "vibrometer")]
    assert json.dumps(memory.snapshot("ada", "vibrometer")) == before


def test_bad_network_parameters_are_refused_when_the_memory_is_made():
    with pytest.raises(MRANError, match="kappa"):
        PreferenceMemory(params={"kappa": -1.0})
    with pytest.raises(MRANError):
        PreferenceMemory(params={"colour": "red"})


def test_snapshots_from_another_thread_while_the_control_thread_trains():
    memory = PreferenceMemory()
    ticks = 3000
    done = threading.Event()
    seen: list[int] = []
    failures: list[BaseException] = []

    def reader() -> None:
        try:
            while not done.is_set():
                snap = memory.snapshot("ada", "vibrometer")
                net = MRAN.from_state(json.loads(json.dumps(snap["state"])))
                assert net.n_units <= 3
                seen.append(snap["revision"])
        except BaseException as exc:  # pragma: no cover - reported below
            failures.append(exc)

    thread = threading.Thread(target=reader)
    thread.start()
    try:
        for tick in range(ticks):
            p = (P, Q, [0.0, 0.0, 0.0])[(tick // 100) % 3]
            memory.train("ada", "vibrometer", p, 0.002 if tick % 2 else -0.002)
            memory.calc("ada", "vibrometer", p)
    finally:
        done.set()
        thread.join()
    assert not failures
    assert seen and seen == sorted(seen)
    assert memory.revision("ada", "vibrometer") == ticks


def test_forget_n_units_and_load_at_a_stored_revision():
    # forget, n_units and load(revision=) were added for the service's persistence.
    memory = PreferenceMemory(params={"window": 1})
    memory.train("ada", "vibrometer", P, 0.2)
    assert memory.n_units("ada", "vibrometer") == 1 and memory.n_units("bob", "gripper") == 0
    assert memory.forget("ada", "vibrometer") == 2
    assert memory.calc("ada", "vibrometer", P) == 0.0 and memory.keys() == []
    saved = PreferenceMemory(params={"window": 1})
    saved.train("bob", "gripper", Q, -0.1)
    state = saved.snapshot("bob", "gripper")["state"]
    memory.load("bob", "gripper", state, revision=41)
    assert memory.revision("bob", "gripper") == 41
    memory.load("bob", "gripper", state, revision=3)  # never goes back
    assert memory.revision("bob", "gripper") == 41
    assert memory.calc("bob", "gripper", Q) == -0.1
