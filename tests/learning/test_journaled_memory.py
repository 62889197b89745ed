"""The journaled memory: trainings kept until committed, and moves onto a newer network."""

from __future__ import annotations

import numpy as np
import pytest

from app.learning import MRAN
from app.learning.journaled_memory import JournaledMemory

P = [1.9, 0.1, 1.0]  # [m]
Q = [2.0, -0.4, 0.7]


def test_each_training_is_journaled_with_its_revision_until_dropped() -> None:
    memory = JournaledMemory()
    for error in (0.02, -0.02, 0.02):
        memory.train("ada", "probe", P, error)
    entries = memory.journal_after("ada", "probe", 0)
    assert [e.revision for e in entries] == [1, 2, 3] and [e.error for e in entries] == [0.02, -0.02, 0.02]
    assert entries[0].position == tuple(P)
    assert [e.revision for e in memory.journal_after("ada", "probe", 2)] == [3]
    memory.drop_journal("ada", "probe", 2)
    assert [e.revision for e in memory.journal_after("ada", "probe", 0)] == [3]
    assert memory.journal_after("ada", "other", 0) == []


def test_install_replays_what_the_new_network_does_not_hold() -> None:
    memory = JournaledMemory()
    memory.train("ada", "probe", Q, 0.02)  # revision 1: held by the new network
    memory.train("ada", "probe", Q, 0.02)  # revision 2: trained while it was made
    newer = MRAN.from_units(np.array([P]), np.full((1, 3), 0.2), np.array([-0.1]), **memory.params)
    held = newer.copy()
    held.learn_error(Q, 0.02)
    expected = held.copy()
    expected.learn_error(Q, 0.02)
    revision = memory.install("ada", "probe", held, replayed_through=1)
    assert revision == 3, "an install is a change"
    assert memory.calc("ada", "probe", P) == pytest.approx(expected.predict_one(P), abs=0)
    assert memory.calc("ada", "probe", Q) == expected.predict_one(Q)
    assert memory.journal_after("ada", "probe", 0) != [], "only a commit drops the journal"


def test_installing_no_network_forgets_unless_something_is_left_to_replay() -> None:
    memory = JournaledMemory()
    memory.train("ada", "probe", P, 0.02)
    memory.install("ada", "probe", None, replayed_through=1)
    assert memory.calc("ada", "probe", P) == 0.0 and memory.keys() == []
    fresh = MRAN(3, **memory.params)
    for _ in range(3):  # revisions 3-5, after the forget
        memory.train("ada", "probe", Q, 0.02)
        fresh.learn_error(Q, 0.02)
    memory.install("ada", "probe", None, replayed_through=2)
    assert memory.calc("ada", "probe", Q) == fresh.predict_one(Q) != 0.0
